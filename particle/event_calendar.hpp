#pragma once
// Event calendar: a complete binary tournament tree over one key per particle.
//
// Invariants (checked by tests/particle/test_event_calendar.cpp):
//  - node k (1 <= k < 2P) holds the smallest (time, index) among the leaves below it, where the
//    leaves are nodes P..2P-1, leaf P+i belongs to particle i, and unused leaves hold +infinity;
//  - siblings 2k and 2k+1 are adjacent in memory, so one update touches one cache line a level;
//  - ties are broken by the lower particle index, so the order of events is deterministic.
// update() costs log2(P) comparisons whatever the event; top() is O(1).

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

    // Sets particle i's next event time and restores the invariant on the path to the root.
    // Early exit: once the entry coming up from below neither was nor beats a node's winner,
    // no ancestor can change (the node's winner already beat i's old time, which every entry
    // below it that i beat is no earlier than).
    void update(std::int32_t i, double time) {
        std::size_t k = leaves_ + static_cast<std::size_t>(i);
        nodes_[k].time = time;
        Entry up = nodes_[k];
        for (k >>= 1; k >= 1; k >>= 1) {
            Entry& node = nodes_[k];
            if (node.index == i) {
                node = better(nodes_[2 * k], nodes_[2 * k + 1]);
            } else if (beats(up, node)) {
                node = up;
            } else {
                return;
            }
            up = node;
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
    static bool beats(const Entry& a, const Entry& b) {
        return a.time < b.time || (a.time == b.time && a.index < b.index);
    }
    static const Entry& better(const Entry& a, const Entry& b) { return beats(b, a) ? b : a; }
    void rebuild() {
        for (std::size_t k = leaves_ - 1; k >= 1; --k)
            nodes_[k] = better(nodes_[2 * k], nodes_[2 * k + 1]);
    }

    std::size_t leaves_ = 1;
    std::vector<Entry> nodes_;
};

} // namespace granflow::particle
