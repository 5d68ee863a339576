// Elastic hard disks and spheres against independent numbers: conservation to round-off,
// Henderson's and Carnahan-Starling's equations of state from the collision virial, and
// Enskog's collision frequency (docs/physics.md sections 1-2).

#include "engine.hpp"
#include "initial_state.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granflow;
using namespace granflow::particle;

namespace {

template <int D>
Engine<D> equilibrium(std::size_t N, double phi, std::uint64_t seed) {
    const double L = std::pow(N / physics::number_density(D, phi), 1.0 / D);
    Random rng(seed);
    auto r = random_positions<D>(N, L, rng);
    auto v = maxwellian_velocities<D>(N, 1.0, rng);
    Engine<D> e(L, r, v, EngineOptions{});
    e.run_until_collisions(5 * N); // 10 collisions per particle to forget the start
    e.reset_clock();
    return e;
}

template <int D>
double kinetic_energy(const Engine<D>& e) {
    double s = 0;
    for (const auto& v : e.velocities())
        for (int k = 0; k < D; ++k) s += 0.5 * v[k] * v[k];
    return s;
}

// p* = 1 + W/(d N T t), W the sum of r_ij . Delta p_i over collisions.
template <int D>
double measured_reduced_pressure(const Engine<D>& e) {
    const double N = static_cast<double>(e.size());
    const double T = 2.0 * kinetic_energy(e) / (D * N);
    return 1.0 + e.virial() / (D * N * T * static_cast<double>(e.time()));
}

} // namespace

TEST(ElasticValidation, ConservesEnergyAndMomentumOverAMillionCollisions) {
    auto e = equilibrium<2>(2000, 0.3, 1);
    const double E0 = kinetic_energy(e);
    e.run_until_collisions(1'000'000);
    EXPECT_EQ(e.collisions(), 1'000'000u);
    EXPECT_NEAR(kinetic_energy(e) / E0 - 1.0, 0.0, 1e-10);
    for (double g : e.total_momentum()) EXPECT_NEAR(g, 0.0, 1e-10); // |v| ~ 1, N = 2000
    EXPECT_EQ(e.count_overlaps(1e-9), 0u);
}

TEST(ElasticValidation, SpheresConserveEnergyAndStayApart) {
    auto e = equilibrium<3>(2000, 0.3, 2);
    const double E0 = kinetic_energy(e);
    e.run_until_collisions(1'000'000);
    EXPECT_NEAR(kinetic_energy(e) / E0 - 1.0, 0.0, 1e-10);
    for (double g : e.total_momentum()) EXPECT_NEAR(g, 0.0, 1e-10);
    EXPECT_EQ(e.count_overlaps(1e-9), 0u);
}

class DiskPressure : public ::testing::TestWithParam<double> {};

TEST_P(DiskPressure, MatchesHendersonWithinOnePointFivePercent) {
    const double phi = GetParam();
    auto e = equilibrium<2>(4000, phi, 3);
    e.run_until_collisions(1'000'000);
    const double measured = measured_reduced_pressure(e);
    const double henderson = (1.0 + phi * phi / 8.0) / ((1.0 - phi) * (1.0 - phi));
    ASSERT_NEAR(physics::reduced_pressure(2, phi, 1.0), henderson, 1e-12);
    EXPECT_NEAR(measured / henderson, 1.0, 0.015) << "measured p* = " << measured;
    RecordProperty("measured_pressure", std::to_string(measured));
}

INSTANTIATE_TEST_SUITE_P(Phi, DiskPressure, ::testing::Values(0.1, 0.3));

TEST(ElasticValidation, SpherePressureMatchesCarnahanStarling) {
    const double phi = 0.2;
    auto e = equilibrium<3>(4000, phi, 4);
    e.run_until_collisions(1'000'000);
    const double measured = measured_reduced_pressure(e);
    const double cs = (1 + phi + phi * phi - phi * phi * phi) / std::pow(1 - phi, 3);
    ASSERT_NEAR(physics::reduced_pressure(3, phi, 1.0), cs, 1e-12);
    EXPECT_NEAR(measured / cs, 1.0, 0.015) << "measured p* = " << measured;
}

TEST(ElasticValidation, CollisionFrequencyMatchesEnskogAtLowDensity) {
    const double phi = 0.05;
    for (int d : {2, 3}) {
        double measured, enskog;
        if (d == 2) {
            auto e = equilibrium<2>(4000, phi, 5);
            e.run_until_collisions(1'000'000);
            const double T = 2.0 * kinetic_energy(e) / (2 * 4000.0);
            measured = 2.0 * e.collisions() / (4000.0 * static_cast<double>(e.time()));
            enskog = physics::collision_frequency(2, physics::number_density(2, phi), T);
        } else {
            auto e = equilibrium<3>(4000, phi, 6);
            e.run_until_collisions(1'000'000);
            const double T = 2.0 * kinetic_energy(e) / (3 * 4000.0);
            measured = 2.0 * e.collisions() / (4000.0 * static_cast<double>(e.time()));
            enskog = physics::collision_frequency(3, physics::number_density(3, phi), T);
        }
        EXPECT_NEAR(measured / enskog, 1.0, 0.03) << "d = " << d << ", omega = " << measured;
    }
}
