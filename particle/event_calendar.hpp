#pragma once
// Event calendar: a complete binary tournament tree over one key per particle.
//
// Invariants (checked by tests/particle/test_event_calendar.cpp):
//  - node k (1 <= k < 2P) holds the smallest (time, index) among the leaves below it, where the
//    leaves are nodes P..2P-1, leaf P+i belongs to particle i, and unused leaves hold +infinity;
//  - siblings 2k and 2k+1 are adjacent in memory, so one update touches one cache line a level;
//  - ties are broken by the lower particle index, so the order of events is deterministic.
// update() costs log2(P) comparisons whatever the event; top() is O(1).

#include <bit>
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

    explicit EventCalendar(std::size_t n = 0) { resize(n); }

    void resize(std::size_t n) {
        leaves_ = 1;
        while (leaves_ < n) leaves_ <<= 1;
        nodes_.assign(2 * leaves_, Entry{infinity(), -1});
        for (std::size_t i = 0; i < leaves_; ++i)
            nodes_[leaves_ + i] = Entry{infinity(), static_cast<std::int32_t>(i)};
        rebuild();
    }

    static constexpr double infinity() { return std::numeric_limits<double>::infinity(); }

    const Entry& top() const { return nodes_[1]; }

    // The particle with the second-earliest event: the best of the siblings along the winner's
    // path. Their addresses follow from the winner's index alone, so the loads are independent
    // (used to prefetch the next event's data while the current one is processed).
    std::int32_t runner_up() const {
        std::size_t k = leaves_ + static_cast<std::size_t>(nodes_[1].index);
        double best_time = infinity();
        std::int32_t best = nodes_[1].index;
        for (; k > 1; k >>= 1) {
            const Entry& s = nodes_[k ^ 1];
            const bool take = s.time < best_time;
            best_time = take ? s.time : best_time;
            best = take ? s.index : best;
        }
        return best;
    }

    // Sets particle i's next event time and restores the invariant on the path to the root.
    // Replays the tournament along the leaf's path: at each level the running winner meets the
    // sibling subtree's winner. The sibling addresses are known up front, so their loads overlap;
    // the select is done on bit patterns so that the compiler cannot turn it into a branch
    // (the outcome is a coin flip, a branch would mispredict half the time).
    void update(std::int32_t i, double time) {
        std::size_t k = leaves_ + static_cast<std::size_t>(i);
        std::uint64_t up_time = std::bit_cast<std::uint64_t>(time);
        std::uint64_t up_index = static_cast<std::uint32_t>(i);
        nodes_[k] = Entry{time, i};
        while (k > 1) {
            const Entry& sibling = nodes_[k ^ 1];
            // Left wins ties, so equal times go to the lower index.
            const bool take = (sibling.time < time) | ((k & 1) & (sibling.time == time));
            const std::uint64_t mask = -static_cast<std::uint64_t>(take);
            up_time = (std::bit_cast<std::uint64_t>(sibling.time) & mask) | (up_time & ~mask);
            up_index = (static_cast<std::uint32_t>(sibling.index) & mask) | (up_index & ~mask);
            time = std::bit_cast<double>(up_time);
            k >>= 1;
            nodes_[k] = Entry{time, static_cast<std::int32_t>(up_index)};
        }
    }

    // Sets all leaf times at once (size n), then rebuilds the tree bottom-up in O(P).
    template <class TimeOf>
    void assign(std::size_t n, TimeOf time_of) {
        for (std::size_t i = 0; i < leaves_; ++i)
            nodes_[leaves_ + i].time = i < n ? time_of(i) : infinity();
        rebuild();
    }

    double time_of(std::int32_t i) const {
        return nodes_[leaves_ + static_cast<std::size_t>(i)].time;
    }

    std::size_t memory_bytes() const { return nodes_.capacity() * sizeof(Entry); }

  private:
    // Non-short-circuit logic: the comparisons are data-dependent coin flips, so no branches.
    static bool beats(const Entry& a, const Entry& b) {
        return (a.time < b.time) | ((a.time == b.time) & (a.index < b.index));
    }
    const Entry& better_child(std::size_t k) const {
        return nodes_[2 * k + static_cast<std::size_t>(beats(nodes_[2 * k + 1], nodes_[2 * k]))];
    }
    void rebuild() {
        for (std::size_t k = leaves_ - 1; k >= 1; --k) nodes_[k] = better_child(k);
    }

    std::size_t leaves_ = 1;
    std::vector<Entry> nodes_;
};

} // namespace granflow::particle
