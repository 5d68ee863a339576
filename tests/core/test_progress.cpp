// The progress line's time left: from the recent rate, not the whole run's average.

#include "granflow/progress.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

using granflow::Progress;

TEST(Progress, TimeLeftAtASteadyRateIsTheRemainingSpanOverTheRate) {
    const std::vector<std::pair<double, double>> s = {{0, 0}, {10, 10}, {20, 20}};
    EXPECT_NEAR(Progress::time_left(s, 100.0, 60.0), 80.0, 1e-12);
    // A restart's span starts at its own value.
    const std::vector<std::pair<double, double>> r = {{0, 700}, {10, 702}};
    EXPECT_NEAR(Progress::time_left(r, 800.0, 60.0), 490.0, 1e-12);
}

// A run that slows down twentyfold (0.9 per second to t = 100 s, then 0.05): at t = 200 s the
// last minute's rate says 100 s are left; the whole run's average would say 10.5 s.
TEST(Progress, TimeLeftFollowsARateThatFalls) {
    std::vector<std::pair<double, double>> s;
    for (int t = 0; t <= 200; t += 10)
        s.emplace_back(t, t <= 100 ? 0.9 * t : 90.0 + 0.05 * (t - 100));
    EXPECT_NEAR(Progress::time_left(s, 100.0, 60.0), 100.0, 1e-9);
    EXPECT_NEAR(Progress::time_left(s, 100.0, 1e9), 5.0 * 200.0 / 95.0, 1e-9);
}

TEST(Progress, TimeLeftIsUnknownBeforeTheValueMoves) {
    EXPECT_TRUE(std::isnan(Progress::time_left({}, 100.0, 60.0)));
    EXPECT_TRUE(std::isnan(Progress::time_left({{0, 5}}, 100.0, 60.0)));
    EXPECT_TRUE(std::isnan(Progress::time_left({{0, 5}, {10, 5}}, 100.0, 60.0)));
}
