#include "event_calendar.hpp"

#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <vector>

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

TEST(EventCalendar, TiesAcrossGroupsGoToTheLowerIndex) {
    // Indices 3, 20 and 35 lie in three different groups of eight and three subtrees.
    EventCalendar cal(40);
    cal.assign(40, [](std::size_t i) { return i == 3 || i == 20 || i == 35 ? 0.5 : 1.0 + i; });
    EXPECT_EQ(cal.top().index, 3);
    cal.update(3, 0.75);
    EXPECT_EQ(cal.top().index, 20);
    cal.update(20, 0.75);
    EXPECT_EQ(cal.top().index, 35);
    cal.update(35, 0.75);
    EXPECT_EQ(cal.top().index, 3);
}

// next_two() is a prefetch hint that leaves out the winner's group mates (and, at large sizes,
// the bottom levels): outside those cases it must name the second and third events exactly.
TEST(EventCalendar, NextTwoNameTheSecondAndThirdEvents) {
    const std::size_t n = 1000;
    EventCalendar cal(n);
    std::vector<double> key(n);
    Random rng(7);
    for (std::size_t i = 0; i < n; ++i) {
        key[i] = rng.uniform();
        cal.update(static_cast<std::int32_t>(i), key[i]);
    }
    int checked_second = 0, checked_third = 0;
    for (int step = 0; step < 5000; ++step) {
        const auto i = static_cast<std::int32_t>(rng.below(n));
        key[i] = rng.uniform();
        cal.update(i, key[i]);
        std::vector<std::size_t> order(n);
        for (std::size_t k = 0; k < n; ++k) order[k] = k;
        std::partial_sort(order.begin(), order.begin() + 3, order.end(),
                          [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
        std::int32_t second = -1, third = -1;
        cal.next_two(second, third);
        const auto group = [](std::size_t k) { return k / EventCalendar::kGroup; };
        if (group(order[1]) == group(order[0])) continue;
        ++checked_second;
        ASSERT_EQ(second, static_cast<std::int32_t>(order[1]));
        if (group(order[2]) == group(order[0]) || group(order[2]) == group(order[1])) continue;
        ++checked_third;
        ASSERT_EQ(third, static_cast<std::int32_t>(order[2]));
    }
    EXPECT_GT(checked_second, 4500);
    EXPECT_GT(checked_third, 4000);
}
