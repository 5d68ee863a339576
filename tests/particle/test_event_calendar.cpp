#include "event_calendar.hpp"

#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <limits>

using granflow::Random;
using granflow::particle::EventCalendar;

TEST(EventCalendar, TopIsAlwaysTheMinimumUnderRandomUpdates) {
    const std::size_t n = 1000;
    EventCalendar cal(n);
    std::vector<double> key(n, EventCalendar::infinity());
    Random rng(5);
    for (int step = 0; step < 20000; ++step) {
        const auto i = static_cast<std::int32_t>(rng.below(n));
        key[i] = rng.uniform() < 0.05 ? EventCalendar::infinity() : rng.uniform();
        cal.update(i, key[i]);
        std::size_t best = 0;
        for (std::size_t k = 1; k < n; ++k)
            if (key[k] < key[best]) best = k;
        if (key[best] == EventCalendar::infinity()) continue;
        ASSERT_EQ(cal.top().index, static_cast<std::int32_t>(best));
        ASSERT_EQ(cal.top().time, key[best]);
        ASSERT_EQ(cal.time_of(i), key[i]);
    }
}

TEST(EventCalendar, TiesGoToTheLowerIndexAndAssignRebuilds) {
    EventCalendar cal(7); // not a power of two: padded leaves must never win
    cal.assign(7, [](std::size_t i) { return i == 2 || i == 5 ? 1.0 : 2.0 + i; });
    EXPECT_EQ(cal.top().index, 2);
    cal.update(2, 3.0);
    EXPECT_EQ(cal.top().index, 5);
    cal.update(1, 1.0);
    EXPECT_EQ(cal.top().index, 1);
    cal.assign(7, [](std::size_t) { return EventCalendar::infinity(); });
    EXPECT_EQ(cal.top().time, EventCalendar::infinity());
}
