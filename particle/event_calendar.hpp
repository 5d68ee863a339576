#pragma once
// Event calendar for large systems: a two-level calendar queue (a ladder queue after Tang, Goh
// and Thng 2005; the two-level queues of Paul 2007 and DynamO follow the same idea) with a
// sorted run for the present.
//
// Why: at 10^6 particles the tournament tree (event_calendar.hpp) is 12 MB touched at a
// random place by every update, about six cold lines each; with ~3.4 updates per collision that
// was ~40 % of the lines an event misses. Here an update writes the particle's time and
// appends one entry to the tail of a bucket, and the tails in use are few enough to stay in
// cache: the fine buckets of the present window and a short ring of coarse ones beyond it.
//
// Layout (f(t) = floor((t - origin) / width) is the fine bucket of a time, f / 2^kFineBits its
// coarse bucket):
//  - time_[i] is particle i's current event time, the calendar's truth;
//  - run_: the current fine bucket's entries, sorted descending by (time, index), so the next
//    event is at its back; the rare entry that falls in the current bucket joins it in order;
//  - fine_: 2^kFineBits buckets of the current coarse bucket (the window), filed as they come;
//  - coarse_: a ring of coarse buckets beyond the window; far_: anything later;
//  - entries are never removed when a particle's time changes: an entry is valid only while
//    its time equals time_[index], and stale ones are dropped when met (a window is split or
//    a fine bucket loaded).
// f is a monotone function of the time, so events come out in exactly increasing
// (time, index) order, ties to the lower index: the same order as the tree's, the same run.
// Invariants checked by tests/particle/test_event_calendar.cpp.

#include "huge_pages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace granflow::particle {

class EventCalendar {
  public:
    struct Entry {
        double time;
        std::int32_t index;
    };

    // Fine buckets a window (log2) and entries a fine bucket aimed at when the width is
    // chosen: a window of 32768 events, whose 1024 tails (64 KiB) stay in the L2 cache.
    static constexpr int kFineBits = 10;
    static constexpr double kPerBucket = 32.0;

    static constexpr double infinity() { return std::numeric_limits<double>::infinity(); }

    // max_fine_bits: a smaller window for tests, so that few events cross many windows.
    explicit EventCalendar(std::size_t n = 0, int max_fine_bits = kFineBits)
        : max_fine_bits_(max_fine_bits) {
        resize(n);
    }

    void resize(std::size_t n) {
        time_.assign(n, infinity());
        refile();
    }

    // Removes and returns the earliest valid event (time +infinity when there is none). The
    // caller then gives that particle its next time with update().
    Entry pop() {
        for (;;) {
            while (!run_.empty()) {
                const Entry e = run_.back();
                run_.pop_back();
                if (valid(e)) {
                    ++popped_since_refile_;
                    return e;
                }
            }
            if (!load_next()) return Entry{infinity(), -1};
        }
    }

    // The k-th event after the one just popped (k >= 1) when the current bucket holds it,
    // else index -1. Possibly stale: for prefetching only.
    Entry ahead(std::size_t k) const {
        return k <= run_.size() ? run_[run_.size() - k] : Entry{infinity(), -1};
    }

    void update(std::int32_t i, double time) {
        time_[static_cast<std::size_t>(i)] = time;
        file(Entry{time, i});
    }

    // Sets all times at once (size n) and refiles everything, choosing the width anew.
    template <class TimeOf>
    void assign(std::size_t n, TimeOf time_of) {
        time_.resize(n);
        for (std::size_t i = 0; i < n; ++i) time_[i] = time_of(i);
        refile();
    }

    double time_of(std::int32_t i) const { return time_[static_cast<std::size_t>(i)]; }

    // What update(i, .) touches in memory that is not already at hand: particle i's time.
    void prefetch_path(std::int32_t i) const {
        __builtin_prefetch(&time_[static_cast<std::size_t>(i)], 1);
    }

    std::size_t memory_bytes() const {
        std::size_t bytes = time_.capacity() * sizeof(double) +
                            (run_.capacity() + far_.capacity()) * sizeof(Entry) +
                            (fine_.capacity() + coarse_.capacity()) * sizeof(std::vector<Entry>);
        for (const auto& b : fine_) bytes += b.capacity() * sizeof(Entry);
        for (const auto& b : coarse_) bytes += b.capacity() * sizeof(Entry);
        return bytes;
    }

  private:
    static constexpr std::int64_t kBeyond = std::numeric_limits<std::int64_t>::max() / 2;

    // The fine bucket of a time: monotone in t (IEEE subtraction, multiplication by a positive
    // number and floor are), so a later time never lands in an earlier bucket.
    std::int64_t fine_of(double t) const {
        const double b = std::floor((t - origin_) * inverse_width_);
        return b < 1.0e18 ? static_cast<std::int64_t>(std::max(b, 0.0)) : kBeyond;
    }
    std::int64_t ring() const { return static_cast<std::int64_t>(coarse_.size()); } // 2^k

    void file(const Entry& e) {
        if (e.time == infinity()) return;
        const std::int64_t f = fine_of(e.time);
        if (f <= current_) {
            // The current bucket: into the sorted run, in order (rare at large N).
            run_.insert(std::upper_bound(run_.begin(), run_.end(), e, later_first), e);
            return;
        }
        place(e, f);
    }

    // Files an entry of fine bucket f beyond the current one: into the window, the coarse
    // ring (the next ring() coarse buckets) or the far list.
    void place(const Entry& e, std::int64_t f) {
        const std::int64_t c = f >> fine_bits_;
        if (c == window_) {
            fine_[static_cast<std::size_t>(f & fine_mask_)].push_back(e);
            ++in_fine_;
        } else if (c - window_ <= ring()) {
            coarse_[static_cast<std::size_t>(c & (ring() - 1))].push_back(e);
            ++in_coarse_;
        } else {
            far_.push_back(e);
            far_first_ = std::min(far_first_, c);
        }
    }

    // Descending by (time, index): the earliest event sits at the back. A function object,
    // so that std::sort inlines it (through a function pointer it cost 4 % of the in-cache
    // engine).
    struct LaterFirst {
        bool operator()(const Entry& a, const Entry& b) const {
            return a.time > b.time || (a.time == b.time && a.index > b.index);
        }
    };
    static constexpr LaterFirst later_first{};

    bool valid(const Entry& e) const { return time_[static_cast<std::size_t>(e.index)] == e.time; }

    // Moves the next non-empty fine bucket into the run; false when no valid event is left.
    bool load_next() {
        for (;;) {
            if (in_fine_ == 0) {
                // The window is spent: open the next coarse bucket that holds anything.
                if (in_coarse_ == 0 && far_.empty()) return false;
                if (in_coarse_ == 0 ||
                    (far_.size() > time_.size() / 4 && popped_since_refile_ > time_.size())) {
                    // Only far entries left, or many of them (the gas's events have spread
                    // out, as in a cooling gas): refile from the truth with a new width (a
                    // refile leaves the run empty; what is left is loaded on the next turn).
                    refile();
                    continue;
                }
                open_next_window();
                continue;
            }
            ++current_;
            std::vector<Entry>& b = fine_[static_cast<std::size_t>(current_ & fine_mask_)];
            if (b.empty()) continue;
            in_fine_ -= b.size();
            // A bucket far fuller than aimed at: the width no longer fits the times (a first
            // fill before any prediction, a gas that sped up). Choose it anew, but not again
            // within n events, so that many equal times cannot make this loop.
            if (b.size() > 16 * static_cast<std::size_t>(kPerBucket) &&
                popped_since_refile_ > time_.size()) {
                b.clear();
                refile();
                popped_since_refile_ = 0;
                continue;
            }
            run_.clear();
            for (const Entry& e : b)
                if (valid(e)) run_.push_back(e);
            b.clear();
            if (run_.empty()) continue;
            std::sort(run_.begin(), run_.end(), later_first);
            return true;
        }
    }

    // The next coarse bucket with entries becomes the window: its valid entries are split into
    // the fine buckets (their times read ahead, since they sit at random places). Then far
    // entries are moved into the ring once it reaches half a lap past the first of them, so
    // each is read about once per half lap, not once per window.
    void open_next_window() {
        std::int64_t c = window_ + 1;
        while (coarse_[static_cast<std::size_t>(c & (ring() - 1))].empty()) ++c;
        window_ = c;
        current_ = (c << fine_bits_) - 1;
        std::vector<Entry>& b = coarse_[static_cast<std::size_t>(c & (ring() - 1))];
        in_coarse_ -= b.size();
        constexpr std::size_t kAhead = 16;
        for (std::size_t k = 0; k < b.size(); ++k) {
            if (k + kAhead < b.size())
                __builtin_prefetch(&time_[static_cast<std::size_t>(b[k + kAhead].index)]);
            if (valid(b[k])) place(b[k], fine_of(b[k].time)); // into the new window
        }
        // Before the spill, for this slot now stands for coarse bucket c + ring(). Its memory
        // goes too: every slot in turn holds a whole window's entries, and keeping each slot's
        // largest fill would hold about four entries per particle.
        std::vector<Entry>().swap(b);
        if (window_ + 1 + ring() / 2 > far_first_) spill_far();
    }

    void spill_far() {
        std::vector<Entry> far;
        far.swap(far_);
        far_first_ = kBeyond;
        for (const Entry& e : far)
            if (valid(e)) place(e, fine_of(e.time));
    }

    // Empties every bucket and files each particle's current time anew. The width is chosen
    // for kPerBucket entries a fine bucket at the density of the coming events, N / (mean
    // lead), the mean lead taken as median / ln 2 from a sample (robust against the few
    // particles whose next event lies far ahead: the slowest in a cooling gas). The coarse
    // ring then spans about four mean leads.
    void refile() {
        const std::size_t n = time_.size();
        popped_since_refile_ = n + 1; // a badly sized bucket may refile at once
        // A window of at most a quarter of the events (small systems would otherwise spread
        // theirs thinly over 1024 buckets), at least 16 buckets.
        fine_bits_ = std::min(4, max_fine_bits_);
        while (fine_bits_ < max_fine_bits_ &&
               static_cast<double>(std::size_t{2} << fine_bits_) * kPerBucket <=
                   0.25 * static_cast<double>(n))
            ++fine_bits_;
        fine_mask_ = (std::int64_t{1} << fine_bits_) - 1;
        std::size_t ring = 16;
        const std::size_t fine = std::size_t{1} << fine_bits_;
        while (static_cast<double>(ring * fine) * kPerBucket < 4.0 * static_cast<double>(n))
            ring <<= 1;
        for (auto& b : fine_) b.clear();
        for (auto& b : coarse_) b.clear();
        if (fine_.size() != fine) fine_.assign(fine, {});
        if (coarse_.size() != ring) coarse_.assign(ring, {});
        run_.clear();
        far_.clear();
        in_fine_ = in_coarse_ = 0;
        far_first_ = kBeyond;
        double earliest = infinity();
        std::size_t finite = 0;
        for (double t : time_)
            if (t != infinity()) {
                earliest = std::min(earliest, t);
                ++finite;
            }
        origin_ = finite > 0 ? earliest : 0.0;
        double width = 1.0;
        if (finite > 0) {
            const std::size_t step = std::max<std::size_t>(1, n / 4096);
            sample_.clear();
            for (std::size_t i = 0; i < n; i += step)
                if (time_[i] != infinity()) sample_.push_back(time_[i] - earliest);
            if (!sample_.empty()) {
                auto mid = sample_.begin() + static_cast<std::ptrdiff_t>(sample_.size() / 2);
                std::nth_element(sample_.begin(), mid, sample_.end());
                const double mean_lead = *mid / std::log(2.0);
                if (mean_lead > 0.0) width = kPerBucket * mean_lead / static_cast<double>(finite);
            }
        }
        inverse_width_ = width > 1e-290 ? 1.0 / width : 1.0; // never +inf: 0 * inf is NaN
        window_ = 0; // window 0 is open, its first bucket not yet loaded
        current_ = -1;
        for (std::size_t i = 0; i < n; ++i)
            if (time_[i] != infinity()) file(Entry{time_[i], static_cast<std::int32_t>(i)});
    }

    int max_fine_bits_, fine_bits_ = 4;
    std::int64_t fine_mask_ = 15;
    HugeVector<double> time_;
    std::vector<std::vector<Entry>> fine_, coarse_;
    std::vector<Entry> run_, far_;
    std::vector<double> sample_;
    std::size_t in_fine_ = 0, in_coarse_ = 0, popped_since_refile_ = 0;
    std::int64_t window_ = 0, current_ = -1, far_first_ = kBeyond;
    double origin_ = 0.0, inverse_width_ = 1.0;
};

} // namespace granflow::particle
