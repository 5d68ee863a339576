#pragma once
// Event calendar: a tournament tree over groups of eight particles' event times.
//
// Layout (why: at 10^6 particles the calendar is touched on every event at a random place, so
// its size and the number of cold levels an update crosses set much of the cost per event):
//  - the event times of particles 8g..8g+7 sit in one 64-byte line (group g);
//  - a complete binary tree over the groups: node k (1 <= k < 2G) holds the smallest
//    (time, index) among the particles below it, leaf G+g holds group g's smallest, and
//    padding particles hold +infinity;
//  - siblings 2k and 2k+1 are adjacent in memory, so one update touches one line a level;
//  - ties go to the lower particle index at every level, so the winner is the smallest
//    (time, index) pair and the order of events is the same as with one leaf per particle.
// 12 bytes per particle instead of 32, and three levels fewer than a tree with one leaf per
// particle. Invariants checked by tests/particle/test_event_calendar.cpp.
// update() costs one group scan and log2(G) comparisons whatever the event; top() is O(1).

#include <array>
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

    static constexpr int kGroup = 8;

    explicit EventCalendar(std::size_t n = 0) { resize(n); }

    void resize(std::size_t n) {
        groups_ = 1;
        while (groups_ * kGroup < n) groups_ <<= 1;
        const int depth = std::bit_width(groups_) - 1;
        look_ahead_skip_ = depth > kLookAheadLevels ? depth - kLookAheadLevels : 0;
        times_.assign(groups_, Group{});
        for (Group& g : times_) g.time.fill(infinity());
        nodes_.assign(2 * groups_, Entry{infinity(), -1});
        for (std::size_t g = 0; g < groups_; ++g) nodes_[groups_ + g] = group_best(g);
        rebuild();
    }

    static constexpr double infinity() { return std::numeric_limits<double>::infinity(); }

    const Entry& top() const { return nodes_[1]; }

    // The particles with (almost always) the second- and third-earliest events, used only to
    // prefetch the next events' data while the current one is processed. The runner-up is the
    // best of the siblings along the winner's path; the third is the better of the second-best
    // of those siblings and the best of the siblings along the runner-up's path inside its
    // subtree. Only the top kLookAheadLevels levels are read, and the winner's group mates are
    // left out: the missed cases have probability ~2^skip / G, and the lines below are cold
    // at large sizes (reading them cost more than the prefetch saved).
    void next_two(std::int32_t& second, std::int32_t& third) const {
        const std::size_t winner_leaf =
            groups_ + static_cast<std::size_t>(nodes_[1].index) / kGroup;
        Best best, next;
        std::size_t best_node = 1;
        for (std::size_t k = winner_leaf >> look_ahead_skip_; k > 1; k >>= 1) {
            const std::size_t s = k ^ 1;
            const std::uint64_t t = std::bit_cast<std::uint64_t>(nodes_[s].time);
            const std::uint64_t index = static_cast<std::uint32_t>(nodes_[s].index);
            // Branch-free: the new sibling displaces best (best moves to next) or only next.
            const std::uint64_t beats_best = -static_cast<std::uint64_t>(t < best.time);
            const std::uint64_t beats_next = -static_cast<std::uint64_t>(t < next.time);
            next.time = (best.time & beats_best) |
                        (((t & beats_next) | (next.time & ~beats_next)) & ~beats_best);
            next.index = (best.index & beats_best) |
                         (((index & beats_next) | (next.index & ~beats_next)) & ~beats_best);
            best.time = (t & beats_best) | (best.time & ~beats_best);
            best.index = (index & beats_best) | (best.index & ~beats_best);
            best_node = (s & beats_best) | (best_node & ~beats_best);
        }
        const std::size_t second_leaf = groups_ + best.index / kGroup;
        for (std::size_t k = second_leaf >> look_ahead_skip_; k > best_node; k >>= 1)
            next.consider(nodes_[k ^ 1]);
        second = static_cast<std::int32_t>(best.index);
        third = static_cast<std::int32_t>(next.index);
    }

    // Sets particle i's next event time and restores the invariant on the path to the root.
    // Replays the tournament along the group's path: at each level the running winner meets
    // the sibling subtree's winner. The sibling addresses are known up front, so their loads
    // overlap; the select is done on bit patterns so that the compiler cannot turn it into a
    // branch (the outcome is a coin flip, a branch would mispredict half the time).
    void update(std::int32_t i, double time) {
        const std::size_t g = static_cast<std::size_t>(i) / kGroup;
        times_[g].time[static_cast<std::size_t>(i) % kGroup] = time;
        const Entry best = group_best(g);
        std::size_t k = groups_ + g;
        time = best.time;
        std::uint64_t up_time = std::bit_cast<std::uint64_t>(time);
        std::uint64_t up_index = static_cast<std::uint32_t>(best.index);
        nodes_[k] = best;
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

    // Sets all times at once (size n), then rebuilds the tree bottom-up in O(n).
    template <class TimeOf>
    void assign(std::size_t n, TimeOf time_of) {
        for (std::size_t g = 0; g < groups_; ++g) {
            for (std::size_t m = 0; m < kGroup; ++m) {
                const std::size_t i = g * kGroup + m;
                times_[g].time[m] = i < n ? time_of(i) : infinity();
            }
            nodes_[groups_ + g] = group_best(g);
        }
        rebuild();
    }

    double time_of(std::int32_t i) const {
        return times_[static_cast<std::size_t>(i) / kGroup]
            .time[static_cast<std::size_t>(i) % kGroup];
    }

    // Prefetches what an update of particle i touches in the cold part of the calendar: its
    // group's line and the bottom levels of the group's path (the upper levels stay cached).
    void prefetch_path(std::int32_t i) const {
        const std::size_t g = static_cast<std::size_t>(i) / kGroup;
        __builtin_prefetch(&times_[g], 1);
        for (std::size_t k = groups_ + g, level = 0; k > 1 && level < 4; k >>= 1, ++level)
            __builtin_prefetch(&nodes_[k], 1);
    }

    std::size_t memory_bytes() const {
        return times_.capacity() * sizeof(Group) + nodes_.capacity() * sizeof(Entry);
    }

  private:
    // A running minimum on bit patterns (times are non-negative or +inf, so their bit patterns
    // order like the values), branch-free.
    struct Best {
        std::uint64_t time = std::bit_cast<std::uint64_t>(infinity());
        std::uint64_t index = 0;
        void consider(const Entry& e) {
            const std::uint64_t t = std::bit_cast<std::uint64_t>(e.time);
            const std::uint64_t mask = -static_cast<std::uint64_t>(t < time);
            time = (t & mask) | (time & ~mask);
            index = (static_cast<std::uint32_t>(e.index) & mask) | (index & ~mask);
        }
    };
    struct alignas(64) Group {
        std::array<double, kGroup> time;
    };

    // The smallest (time, index) of a group, branch-free; strict < keeps the lower index on
    // ties.
    Entry group_best(std::size_t g) const {
        const Group& grp = times_[g];
        double best_time = grp.time[0];
        int best = 0;
        for (int m = 1; m < kGroup; ++m) {
            const double t = grp.time[static_cast<std::size_t>(m)];
            const bool take = t < best_time;
            best_time = take ? t : best_time;
            best = take ? m : best;
        }
        return Entry{best_time,
                     static_cast<std::int32_t>(g * kGroup + static_cast<std::size_t>(best))};
    }

    // Non-short-circuit logic: the comparisons are data-dependent coin flips, so no branches.
    static bool beats(const Entry& a, const Entry& b) {
        return (a.time < b.time) | ((a.time == b.time) & (a.index < b.index));
    }
    const Entry& better_child(std::size_t k) const {
        return nodes_[2 * k + static_cast<std::size_t>(beats(nodes_[2 * k + 1], nodes_[2 * k]))];
    }
    void rebuild() {
        for (std::size_t k = groups_ - 1; k >= 1; --k) nodes_[k] = better_child(k);
    }

    static constexpr int kLookAheadLevels = 12; // 2^13 nodes of 16 bytes: 128 KiB
    std::size_t groups_ = 1;
    int look_ahead_skip_ = 0;
    std::vector<Group> times_;
    std::vector<Entry> nodes_;
};

} // namespace granflow::particle
