#include "event_calendar.hpp"

#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

using granflow::Random;
using granflow::particle::EventCalendar;

namespace {

constexpr double kInf = EventCalendar::infinity();

// The smallest (time, index) pair of the reference keys, or -1 when all are infinite.
std::int32_t earliest(const std::vector<double>& key) {
    std::int32_t best = -1;
    for (std::size_t k = 0; k < key.size(); ++k)
        if (key[k] != kInf && (best < 0 || key[k] < key[static_cast<std::size_t>(best)]))
            best = static_cast<std::int32_t>(k);
    return best;
}

// Drives the calendar as the engine does: pop the earliest event, give that particle (and a
// few others, as a collision's partner) new times at or after the present, and compare every
// pop with a brute-force search of the reference keys. Times are drawn on a grid of 1/64, so
// that equal times are common and the tie rule is exercised; `spread` sets how far ahead the
// new times may lie (rare leads of 10^4 mean leads reach the far list), `drift` how the mean
// lead grows with the events (a cooling gas between two rescalings). A window of few fine
// buckets makes a few hundred particles' events cross many windows, the coarse ring and the
// far list, as 10^6 particles' events do with the full window.
void run_against_reference(std::size_t n, int events, double drift, std::uint64_t seed,
                           int max_fine_bits = EventCalendar::kFineBits) {
    EventCalendar cal(n, max_fine_bits);
    std::vector<double> key(n);
    Random rng(seed);
    double now = 0.0, lead = 1.0;
    auto draw = [&] {
        const double u = rng.uniform();
        if (u < 0.01) return kInf;
        const double scale = u < 0.03 ? 1e4 * lead : lead;
        return std::floor((now + scale * -std::log(1.0 - rng.uniform())) * 64.0) / 64.0;
    };
    for (std::size_t i = 0; i < n; ++i) key[i] = draw();
    cal.assign(n, [&](std::size_t i) { return key[i]; });
    for (int step = 0; step < events; ++step) {
        const std::int32_t want = earliest(key);
        const EventCalendar::Entry e = cal.pop();
        if (want < 0) {
            ASSERT_EQ(e.time, kInf);
            break;
        }
        ASSERT_EQ(e.index, want) << "event " << step;
        ASSERT_EQ(e.time, key[static_cast<std::size_t>(want)]) << "event " << step;
        now = e.time;
        lead *= 1.0 + drift;
        key[static_cast<std::size_t>(want)] = draw();
        cal.update(want, key[static_cast<std::size_t>(want)]);
        if (rng.uniform() < 0.7) { // a partner's new time
            const auto j = static_cast<std::int32_t>(rng.below(n));
            key[static_cast<std::size_t>(j)] = draw();
            cal.update(j, key[static_cast<std::size_t>(j)]);
        }
        ASSERT_EQ(cal.time_of(want), key[static_cast<std::size_t>(want)]);
    }
}

} // namespace

TEST(EventCalendar, PopsEventsInTimeOrderWithTiesToTheLowerIndex) {
    run_against_reference(700, 60000, 0.0, 5);
}

TEST(EventCalendar, PopsEventsInTimeOrderAcrossWindowsAndTheFarList) {
    run_against_reference(700, 60000, 0.0, 6, 3);
}

TEST(EventCalendar, KeepsTheOrderWhileTheEventsSpreadOut) {
    // The mean lead grows 20-fold over the run: buckets empty out, the far list fills and the
    // calendar refiles with a new width on the way.
    run_against_reference(400, 40000, 7.5e-5, 9);
    run_against_reference(400, 40000, 7.5e-5, 10, 3);
}

TEST(EventCalendar, TiesGoToTheLowerIndexAndAssignRefiles) {
    EventCalendar cal(7);
    cal.assign(7, [](std::size_t i) { return i == 2 || i == 5 ? 1.0 : 2.0 + i; });
    EventCalendar::Entry e = cal.pop();
    EXPECT_EQ(e.index, 2);
    cal.update(2, 3.5);
    e = cal.pop();
    EXPECT_EQ(e.index, 5);
    EXPECT_EQ(e.time, 1.0);
    cal.update(5, kInf);
    cal.update(1, 1.0); // at the present time, into the current run
    e = cal.pop();
    EXPECT_EQ(e.index, 1);
    EXPECT_EQ(e.time, 1.0);
    cal.update(1, kInf);
    e = cal.pop();
    EXPECT_EQ(e.index, 0);
    EXPECT_EQ(e.time, 2.0);
    cal.assign(7, [](std::size_t) { return kInf; });
    EXPECT_EQ(cal.pop().time, kInf);
}

TEST(EventCalendar, RunsDryWhenEveryTimeIsInfinite) {
    EventCalendar cal(50);
    for (std::int32_t i = 0; i < 50; ++i) cal.update(i, 1.0 + i);
    for (std::int32_t i = 0; i < 50; ++i) {
        const EventCalendar::Entry e = cal.pop();
        ASSERT_EQ(e.index, i);
        cal.update(i, kInf);
    }
    EXPECT_EQ(cal.pop().index, -1);
}

// ahead(k) is a prefetch hint: when no time changes between pops, every index it names must
// be the event popped k events later, and it must name one for most of the events.
TEST(EventCalendar, AheadNamesTheComingEvents) {
    const std::size_t n = 20000;
    EventCalendar cal(n);
    Random rng(7);
    cal.assign(n, [&](std::size_t) { return rng.uniform(); });
    std::vector<std::int32_t> popped;
    std::vector<std::pair<std::size_t, std::int32_t>> named; // (event number, index) named
    for (std::size_t step = 0; step < n; ++step) {
        const EventCalendar::Entry e = cal.pop();
        ASSERT_GE(e.index, 0);
        popped.push_back(e.index);
        for (std::size_t k = 1; k <= 3; ++k)
            if (const std::int32_t a = cal.ahead(k).index; a >= 0) named.emplace_back(step + k, a);
    }
    std::size_t checked = 0;
    for (const auto& [at, index] : named)
        if (at < popped.size()) {
            ASSERT_EQ(popped[at], index) << "event " << at;
            ++checked;
        }
    EXPECT_GT(checked, 3 * n * 9 / 10);
}

// Filled one by one after a start with no finite time (the engine's first predictions), all
// times land in one bucket of the old width; the calendar must choose a width for them.
TEST(EventCalendar, ChoosesANewWidthWhenOneBucketHoldsEverything) {
    const std::size_t n = 5000;
    EventCalendar cal(n);
    Random rng(3);
    std::vector<double> key(n);
    for (std::size_t i = 0; i < n; ++i) {
        key[i] = 0.01 * rng.uniform();
        cal.update(static_cast<std::int32_t>(i), key[i]);
    }
    double last = -1.0;
    for (std::size_t k = 0; k < n; ++k) {
        const EventCalendar::Entry e = cal.pop();
        ASSERT_GE(e.index, 0);
        ASSERT_EQ(e.time, key[static_cast<std::size_t>(e.index)]);
        ASSERT_GE(e.time, last);
        last = e.time;
        key[static_cast<std::size_t>(e.index)] = kInf;
        cal.update(e.index, kInf);
    }
    EXPECT_EQ(cal.pop().time, kInf);
}
