// Inelastic disks in the homogeneous cooling state (docs/physics.md section 2), in a box small
// enough that the HCS is stable: the shear threshold L_perp = 2 pi sqrt(2 eta/(m n zeta)) is about
// 2500 sigma at phi = 0.005, alpha = 0.9 (Gass eta, Enskog zeta), and the box is L = 500.
// The gas is dilute so that N = 1600 particles fit; finite-N bias of the moment ratio in a_2 is
// then O(1/N) = 0.0006, far below the 0.01 tolerance.

#include "engine.hpp"
#include "initial_state.hpp"
#include "observables.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

using namespace granflow;
using namespace granflow::particle;

namespace {

struct CoolingRun {
    std::vector<double> tau, ln_energy, a2;
};

CoolingRun cool(std::size_t N, double L, double alpha, double tau_end, double dtau,
                std::uint64_t seed, double tc = 0.0) {
    Random rng(seed);
    auto r = random_positions<2>(N, L, rng);
    auto v = maxwellian_velocities<2>(N, 1.0, rng);
    EngineOptions opt;
    opt.tc = tc;
    Engine<2> e(L, r, v, opt);
    e.run_until_collisions(5 * N);
    e.set_alpha(alpha);
    e.reset_clock();
    CoolingRun out;
    for (double tau = 0; tau <= tau_end + 1e-9; tau += dtau) {
        e.run_until_collisions(static_cast<std::uint64_t>(std::llround(tau * N / 2.0)));
        double v2, v4;
        e.velocity_moments(v2, v4);
        e.refresh_energy();
        out.tau.push_back(2.0 * e.collisions() / N);
        out.ln_energy.push_back(e.ln_energy_ratio());
        out.a2.push_back(sonine_a2_from_moments(2, v2, v4));
    }
    return out;
}

} // namespace

TEST(CoolingValidation, HaffDecayRateAndSonineCoefficientAtAlpha09) {
    const double alpha = 0.9, phi = 0.005;
    const std::size_t N = 1600;
    const double L = std::sqrt(N / physics::number_density(2, phi));
    const int runs = 24;
    const double tau_start = 20, tau_end = 100;
    // Least-squares slope of ln E against tau over [tau_start, tau_end], pooled over runs;
    // a_2 averaged over the same window.
    double sx = 0, sy = 0, sxx = 0, sxy = 0, count = 0, a2_sum = 0;
    for (int r = 0; r < runs; ++r) {
        const auto run = cool(N, L, alpha, tau_end, 1.0, 100 + r);
        for (std::size_t k = 0; k < run.tau.size(); ++k) {
            if (run.tau[k] < tau_start) continue;
            sx += run.tau[k];
            sy += run.ln_energy[k];
            sxx += run.tau[k] * run.tau[k];
            sxy += run.tau[k] * run.ln_energy[k];
            a2_sum += run.a2[k];
            count += 1;
        }
    }
    const double slope = (count * sxy - sx * sy) / (count * sxx - sx * sx);
    const double a2 = a2_sum / count;
    const double a2_theory = physics::sonine_a2(2, alpha);
    const double g0 = physics::gamma0(2, alpha);
    const double issue_rate = 2 * g0 * (1 + 3 * a2_theory / 16); // docs/physics.md's form
    const double per_collision_rate = physics::hcs_decay_per_collision(2, alpha);
    std::printf("slope %.6f, -2 gamma0 (1 + 3 a2/16) = %.6f, per-collision form %.6f; "
                "a2 measured %.5f, van Noije-Ernst %.5f\n",
                slope, -issue_rate, -per_collision_rate, a2, a2_theory);
    EXPECT_NEAR(-slope / issue_rate, 1.0, 0.01);
    EXPECT_NEAR(-slope / per_collision_rate, 1.0, 0.01);
    EXPECT_NEAR(a2, a2_theory, 0.01);
}

TEST(CoolingValidation, ElasticLimitKeepsEnergyAndMaxwellian) {
    const std::size_t N = 1600;
    const double L = std::sqrt(N / physics::number_density(2, 0.05));
    const auto run = cool(N, L, 1.0, 40, 1.0, 7);
    for (double lnE : run.ln_energy) EXPECT_NEAR(lnE, 0.0, 1e-10);
    const double a2 = std::accumulate(run.a2.begin(), run.a2.end(), 0.0) / run.a2.size();
    // Microcanonical Maxwellian: <c^4>/<c^2>^2 = 2 dN/(dN + 2) exactly, so a2 = -2/(dN + 2).
    EXPECT_NEAR(a2, -2.0 / (2.0 * N + 2.0), 0.01);
}

TEST(CoolingValidation, TcModelKeepsStronglyInelasticDenseGasAdvancing) {
    // alpha = 0.5, phi = 0.4: without the TC model clusters collapse; with t_c = 1e-4 (about
    // 5e-4 initial mean free times) the run reaches tau = 300 and reports how often TC fired.
    const std::size_t N = 2000;
    const double L = std::sqrt(N / physics::number_density(2, 0.4));
    Random rng(11);
    auto r = random_positions<2>(N, L, rng);
    auto v = maxwellian_velocities<2>(N, 1.0, rng);
    EngineOptions opt;
    opt.tc = 1e-4;
    Engine<2> e(L, r, v, opt);
    e.run_until_collisions(5 * N);
    e.set_alpha(0.5);
    e.reset_clock();
    const std::uint64_t target = 300 * N / 2;
    ASSERT_TRUE(e.run_until_collisions(target));
    EXPECT_EQ(e.collisions(), target);
    EXPECT_GT(e.statistics().tc_collisions, 0u);
    EXPECT_GT(static_cast<double>(e.time()), 0.0);
    // It cooled (clusters then slow the decay far below Haff's e^{-112} at this tau).
    EXPECT_LT(e.ln_energy_ratio(), -3.0);
    EXPECT_EQ(e.count_overlaps(1e-9), 0u);
    std::printf("TC collisions: %llu of %llu (%.3f%%), ln E/E0 = %.2f, rescalings %llu\n",
                static_cast<unsigned long long>(e.statistics().tc_collisions),
                static_cast<unsigned long long>(e.collisions()),
                100.0 * e.statistics().tc_collisions / e.collisions(), e.ln_energy_ratio(),
                static_cast<unsigned long long>(e.statistics().rescalings));
}

TEST(CoolingValidation, TenThousandCollisionsPerParticleAtEpsilon01) {
    // tau = 10^4 at epsilon = 0.1 in a box where the HCS is stable (phi = 0.005, L = 400, a
    // third of the shear threshold length 2 pi sqrt(2 eta/(n zeta)) = 1280): E/E0 = e^{-940}, far
    // below the smallest double. The run must reach tau_end, keep ln E exact (on Haff's line), keep
    // t finite, and the work per collision (crossings and stale events) must not grow as the gas
    // cools. (In a box where clusters form the late state is a cold streaming flow whose crossings
    // per collision do grow: that is the physics of that state, not the cooling.)
    const double L = 400.0;
    const auto N = static_cast<std::size_t>(std::lround(physics::number_density(2, 0.005) * L * L));
    Random rng(21);
    Engine<2> e(L, random_positions<2>(N, L, rng), maxwellian_velocities<2>(N, 1.0, rng),
                EngineOptions{});
    e.run_until_collisions(5 * N);
    e.set_alpha(0.9);
    e.reset_clock();
    auto work = [&] {
        const auto& s = e.statistics();
        return static_cast<double>(s.cell_crossings + s.stale_events);
    };
    ASSERT_TRUE(e.run_until_collisions(1000 * N / 2));
    const double early = work() / e.collisions();
    ASSERT_TRUE(e.run_until_collisions(9000 * N / 2));
    const double w0 = work();
    const auto c0 = e.collisions();
    ASSERT_TRUE(e.run_until_collisions(10000 * N / 2));
    const double late = (work() - w0) / (e.collisions() - c0);
    const double tau = 2.0 * e.collisions() / N;
    const double haff = -physics::hcs_decay_per_collision(2, 0.9) * tau;
    std::printf("N = %zu, tau = %.0f: ln E/E0 = %.2f (Haff %.2f), t = %.4Lg, rescalings %llu, "
                "events per collision early %.3f late %.3f\n",
                N, tau, e.ln_energy_ratio(), haff, e.time(),
                static_cast<unsigned long long>(e.statistics().rescalings), early, late);
    EXPECT_TRUE(std::isfinite(e.ln_energy_ratio()));
    EXPECT_EQ(e.energy_ratio(), 0.0); // underflows, as it must
    EXPECT_NEAR(e.ln_energy_ratio() / haff, 1.0, 0.01);
    EXPECT_TRUE(std::isfinite(static_cast<double>(e.time())));
    EXPECT_GT(e.statistics().rescalings, 100u);
    EXPECT_LT(late, 1.2 * early);
    EXPECT_EQ(e.count_overlaps(1e-9), 0u);
}
