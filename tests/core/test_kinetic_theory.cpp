#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace granflow::physics;

TEST(KineticTheory, HendersonAndCarnahanStarlingClosedForms) {
    for (double phi : {0.05, 0.2, 0.4, 0.6}) {
        EXPECT_NEAR(reduced_pressure(2, phi, 1.0), (1 + phi * phi / 8) / std::pow(1 - phi, 2),
                    1e-13);
        EXPECT_NEAR(reduced_pressure(3, phi, 1.0),
                    (1 + phi + phi * phi - std::pow(phi, 3)) / std::pow(1 - phi, 3), 1e-12);
    }
    EXPECT_DOUBLE_EQ(contact_value(2, 0.0), 1.0);
    EXPECT_DOUBLE_EQ(contact_value(3, 0.0), 1.0);
}

TEST(KineticTheory, LogDerivativeOfContactValueMatchesFiniteDifference) {
    for (int d : {2, 3})
        for (double phi : {0.1, 0.3, 0.5}) {
            const double h = 1e-6;
            const double fd =
                (std::log(contact_value(d, phi + h)) - std::log(contact_value(d, phi - h))) /
                (2 * h);
            EXPECT_NEAR(contact_value_log_derivative(d, phi), fd, 1e-7);
        }
}

TEST(KineticTheory, CollisionFrequencyIsEnskogsForm) {
    // 2D: omega = 2 n sigma chi sqrt(pi T/m); 3D: omega = 4 n sigma^2 chi sqrt(pi T/m).
    const double n = 0.3, T = 1.7;
    EXPECT_NEAR(collision_frequency(2, n, T),
                2 * n * contact_value(2, volume_fraction(2, n)) * std::sqrt(std::numbers::pi * T),
                1e-12);
    EXPECT_NEAR(collision_frequency(3, n, T),
                4 * n * contact_value(3, volume_fraction(3, n)) * std::sqrt(std::numbers::pi * T),
                1e-12);
}

TEST(KineticTheory, SonineCoefficientLimitsAndSign) {
    EXPECT_DOUBLE_EQ(sonine_a2(2, 1.0), 0.0);
    EXPECT_DOUBLE_EQ(sonine_a2(3, 1.0), 0.0);
    EXPECT_NEAR(sonine_a2(2, 1.0 / std::sqrt(2.0)), 0.0, 1e-15); // zero crossing at alpha^2 = 1/2
    EXPECT_LT(sonine_a2(2, 0.9), 0.0);
    EXPECT_GT(sonine_a2(2, 0.3), 0.0);
    // alpha = 0.9, d = 2 by hand: 16 * 0.1 * (1 - 1.62) / (57 - 22.5 + 2.43).
    EXPECT_NEAR(sonine_a2(2, 0.9), -0.992 / 36.93, 1e-12);
}

TEST(KineticTheory, DecayPerCollisionIsTwoGammaZeroForMaxwellian) {
    EXPECT_DOUBLE_EQ(gamma0(2, 0.9), (1 - 0.81) / 4);
    EXPECT_DOUBLE_EQ(hcs_decay_per_collision(2, 1.0), 0.0);
    const double a2 = sonine_a2(2, 0.8);
    EXPECT_NEAR(hcs_decay_per_collision(2, 0.8),
                2 * gamma0(2, 0.8) * (1 + 3 * a2 / 16) / (1 - a2 / 16), 1e-15);
    EXPECT_NEAR(haff_temperature_ratio(3.0, 3.0), 0.25, 1e-15);
}
