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
    const double left = done > 0 ? elapsed * (1.0 - done) / done : NAN;
    std::fprintf(stderr, "\r%s  %s %.4g/%.4g (%3.0f%%)  %s  left %s   ", what_.c_str(),
                 variable_.c_str(), value, total_, 100.0 * done, rate.c_str(),
                 clock_text(left).c_str());
    std::fflush(stderr);
    open_ = true;
}

void Progress::finish() {
    if (open_) {
        std::fprintf(stderr, "\n");
        open_ = false;
    }
}

} // namespace granflow
