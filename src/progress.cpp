#include "granflow/progress.hpp"

#include <cmath>
#include <cstdio>
#include <unistd.h>

namespace granflow {

namespace {
std::string clock_text(double seconds) {
    if (!std::isfinite(seconds) || seconds < 0) return "--:--";
    const long s = std::lround(seconds);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
    return buf;
}
} // namespace

bool Progress::terminal() {
    return ::isatty(STDERR_FILENO) == 1;
}

Progress::Progress(std::string what, std::string variable, double start, double total, bool enabled)
    : what_(std::move(what)), variable_(std::move(variable)), start_(start), total_(total),
      enabled_(enabled && terminal()), begin_(std::chrono::steady_clock::now()), last_(begin_) {}

Progress::~Progress() {
    finish();
}

void Progress::update(double value, const std::string& rate) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (open_ && now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - begin_).count();
    const double done = (value - start_) / (total_ - start_);
    if (samples_.empty()) samples_.emplace_back(0.0, start_);
    samples_.emplace_back(elapsed, value);
    // Keep what the window needs (and one sample before it), at most a few hundred.
    constexpr double window = 60.0;
    std::size_t drop = 0;
    while (drop + 2 < samples_.size() && samples_[drop + 1].first < elapsed - window) ++drop;
    samples_.erase(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(drop));
    const double left = time_left(samples_, total_, window);
    std::fprintf(stderr, "\r%s  %s %.4g/%.4g (%3.0f%%)  %s  left %s   ", what_.c_str(),
                 variable_.c_str(), value, total_, 100.0 * done, rate.c_str(),
                 clock_text(left).c_str());
    std::fflush(stderr);
    open_ = true;
}

double Progress::time_left(const std::vector<std::pair<double, double>>& samples, double total,
                           double window) {
    if (samples.size() < 2) return NAN;
    const auto& [t1, v1] = samples.back();
    // The latest sample at least `window` seconds before the last, or the first.
    std::size_t k = 0;
    for (std::size_t i = 0; i + 1 < samples.size(); ++i)
        if (samples[i].first <= t1 - window) k = i;
    const auto& [t0, v0] = samples[k];
    if (!(v1 > v0) || !(t1 > t0)) return NAN;
    return (total - v1) * (t1 - t0) / (v1 - v0);
}

void Progress::finish() {
    if (open_) {
        std::fprintf(stderr, "\n");
        open_ = false;
    }
}

} // namespace granflow
