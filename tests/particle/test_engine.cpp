#include "engine.hpp"
#include "initial_state.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granflow;
using namespace granflow::particle;

TEST(Engine, HeadOnPairCollidesAtTheAnalyticTime) {
    // Centres 3 apart on x, closing at speed 2: contact after (3 - 1)/2 = 1.
    Engine<2> e(10.0, {{2.0, 5.0}, {5.0, 5.0}}, {{1.0, 0.0}, {-1.0, 0.0}}, EngineOptions{0.8});
    ASSERT_TRUE(e.run_until_collisions(1));
    EXPECT_NEAR(static_cast<double>(e.time()), 1.0, 1e-14);
    const auto v = e.velocities();
    EXPECT_NEAR(v[0][0], -0.8, 1e-14); // normal velocities reversed and scaled by alpha
    EXPECT_NEAR(v[1][0], 0.8, 1e-14);
    const auto r = e.positions();
    EXPECT_NEAR(r[1][0] - r[0][0], 1.0, 1e-14);
    EXPECT_NEAR(e.energy_ratio(), 0.64, 1e-14);
}

TEST(Engine, PairMeetsAcrossThePeriodicBoundary) {
    // Through the boundary the centres are 0.5 + 1.5 = 2 apart, closing at speed 1: time 1.
    Engine<2> e(10.0, {{0.5, 5.0}, {8.5, 5.0}}, {{-0.5, 0.0}, {0.5, 0.0}}, EngineOptions{});
    ASSERT_TRUE(e.run_until_collisions(1));
    EXPECT_NEAR(static_cast<double>(e.time()), 1.0, 1e-13);
    const auto r = e.positions();
    double dx = r[0][0] - r[1][0];
    dx -= 10.0 * std::nearbyint(dx / 10.0);
    EXPECT_NEAR(dx, 1.0, 1e-13);
    EXPECT_GT(e.velocities()[0][0], 0.0); // bounced back
}

TEST(Engine, PairInContactAndApproachingCollidesAtOnce) {
    // Placed overlapping by round-off, approaching: must collide now, not pass through.
    Engine<2> e(10.0, {{4.0, 5.0}, {5.0 - 1e-11, 5.0}}, {{1.0, 0.0}, {-1.0, 0.0}}, EngineOptions{});
    ASSERT_TRUE(e.run_until_collisions(1));
    EXPECT_EQ(static_cast<double>(e.time()), 0.0);
    EXPECT_LT(e.velocities()[0][0], 0.0);
    EXPECT_EQ(e.statistics().contact_collisions, 1u);
}

TEST(Engine, SpheresHeadOn3D) {
    Engine<3> e(8.0, {{1.0, 4.0, 4.0}, {1.0, 4.0, 6.5}}, {{0.0, 0.0, 0.25}, {0.0, 0.0, -0.25}},
                EngineOptions{});
    ASSERT_TRUE(e.run_until_collisions(1));
    EXPECT_NEAR(static_cast<double>(e.time()), 3.0, 1e-13);
}

namespace {
Engine<2> cooling_gas(double rescale_factor, std::uint64_t seed = 4, double alpha = 0.7) {
    Random rng(seed);
    const std::size_t N = 400;
    const double L = std::sqrt(N / physics::number_density(2, 0.2));
    EngineOptions opt;
    opt.rescale_factor = rescale_factor;
    Engine<2> e(L, random_positions<2>(N, L, rng), maxwellian_velocities<2>(N, 1.0, rng), opt);
    e.run_until_collisions(1000);
    e.set_alpha(alpha);
    e.reset_clock();
    return e;
}
} // namespace

TEST(Engine, VelocityRescalingLeavesRealTimeAndEnergyExact) {
    // Rescaling whenever E fell by 1.2 versus practically never. The event order is preserved
    // by construction, so the two agree to round-off as long as chaos has not amplified it:
    // 800 collisions (4 per particle) at alpha = 0.5.
    auto often = cooling_gas(1.2, 4, 0.5);
    auto never = cooling_gas(1e300, 4, 0.5);
    often.run_until_collisions(800);
    never.run_until_collisions(800);
    EXPECT_GT(often.statistics().rescalings, 5u);
    EXPECT_EQ(never.statistics().rescalings, 0u);
    EXPECT_LT(often.ln_energy_ratio(), -1.0);
    EXPECT_NEAR(often.ln_energy_ratio(), never.ln_energy_ratio(), 1e-9);
    EXPECT_NEAR(static_cast<double>(often.time() / never.time()), 1.0, 1e-9);
    const auto ra = often.positions(), rb = never.positions();
    for (std::size_t i = 0; i < ra.size(); ++i)
        for (int k = 0; k < 2; ++k) ASSERT_NEAR(ra[i][k], rb[i][k], 1e-8);
    EXPECT_EQ(often.count_overlaps(), 0u);
}

TEST(Engine, StronglyCoolingRunKeepsExactRealUnits) {
    // ln E/E0 falls well below what the scaled velocities could hold unrescaled at this
    // factor (16 per rescaling); t and ln E stay finite and the run reaches its target.
    auto e = cooling_gas(16.0, 5);
    ASSERT_TRUE(e.run_until_collisions(100 * 400 / 2));
    EXPECT_LT(e.ln_energy_ratio(), -5.0);
    EXPECT_TRUE(std::isfinite(e.ln_energy_ratio()));
    EXPECT_TRUE(std::isfinite(static_cast<double>(e.time())));
    EXPECT_GE(e.statistics().rescalings, 2u);
    // The running energy sum agrees with a fresh sum over the velocities.
    const double before = e.ln_energy_ratio();
    e.refresh_energy();
    EXPECT_NEAR(e.ln_energy_ratio(), before, 1e-10);
}

TEST(Engine, SameSeedGivesIdenticalTrajectories) {
    auto a = cooling_gas(16.0, 8), b = cooling_gas(16.0, 8);
    a.run_until_collisions(5000);
    b.run_until_collisions(5000);
    EXPECT_EQ(a.positions(), b.positions());
    EXPECT_EQ(a.velocities(), b.velocities());
    auto c = cooling_gas(16.0, 9);
    c.run_until_collisions(5000);
    EXPECT_NE(a.positions(), c.positions());
}

TEST(Engine, ResortingStorageDoesNotChangeThePhysics) {
    Random rng(3);
    const std::size_t N = 500;
    const double L = std::sqrt(N / physics::number_density(2, 0.3));
    const auto r = random_positions<2>(N, L, rng);
    const auto v = maxwellian_velocities<2>(N, 1.0, rng);
    EngineOptions sorted, unsorted;
    sorted.sort_interval = 2.0;
    unsorted.sort_interval = -1.0;
    Engine<2> a(L, r, v, sorted), b(L, r, v, unsorted);
    a.run_until_collisions(2000);
    b.run_until_collisions(2000);
    EXPECT_GT(a.statistics().resorts, 2u);
    // Resorting re-predicts from scratch: trajectories agree to round-off over a short run.
    const auto ra = a.positions(), rb = b.positions();
    double worst = 0;
    for (std::size_t i = 0; i < N; ++i)
        for (int k = 0; k < 2; ++k) {
            double d = ra[i][k] - rb[i][k];
            d -= L * std::nearbyint(d / L);
            worst = std::max(worst, std::abs(d));
        }
    EXPECT_LT(worst, 1e-8);
}

TEST(Engine, RejectsBadArguments) {
    EXPECT_THROW(Engine<2>(10.0, {{1, 1}}, {{0, 0}}, EngineOptions{}), std::invalid_argument);
    EXPECT_THROW(Engine<2>(10.0, {{1, 1}, {5, 5}}, {{0, 0}, {1, 0}}, EngineOptions{1.5}),
                 std::invalid_argument);
    EXPECT_THROW(Engine<2>(2.5, {{0.5, 0.5}, {1.7, 1.7}}, {{0, 0}, {1, 0}}, EngineOptions{}),
                 std::invalid_argument); // fewer than 3 cells a side
}
