// Transport coefficients against the forms quoted in physics.md section 4, written out here
// independently of the d-dimensional code in gas_model.hpp.

#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace granflow::physics;
constexpr double pi = std::numbers::pi;

TEST(GasModel, TwoDimensionalElasticEnskogIsGass) {
    const GasModel m{2, 0.9, TransportModel::elastic_enskog};
    for (double phi : {0.05, 0.25, 0.5}) {
        const double n = number_density(2, phi), T = 2.3, x = contact_value(2, phi);
        const double eta0 = std::sqrt(T / pi) / 2.0, kappa0 = 4.0 * eta0;
        const auto tc = m.transport(n, T);
        EXPECT_NEAR(tc.eta, eta0 * (1 / x + 2 * phi + (1 + 8 / pi) * phi * phi * x), 1e-13);
        EXPECT_NEAR(tc.eta_bulk, eta0 * (16 / pi) * phi * phi * x, 1e-13);
        EXPECT_NEAR(tc.kappa, kappa0 * (1 / x + 3 * phi + (9.0 / 4 + 4 / pi) * phi * phi * x),
                    1e-12);
        EXPECT_EQ(tc.mu, 0.0);
    }
}

TEST(GasModel, ThreeDimensionalElasticEnskog) {
    const GasModel m{3, 0.8, TransportModel::elastic_enskog};
    for (double phi : {0.05, 0.3}) {
        const double n = number_density(3, phi), T = 0.7, x = contact_value(3, phi);
        const double eta0 = 5.0 / 16.0 * std::sqrt(T / pi), kappa0 = 15.0 / 4.0 * eta0;
        const auto tc = m.transport(n, T);
        EXPECT_NEAR(tc.eta,
                    eta0 * (std::pow(1 + 8 * phi * x / 5, 2) / x + 768 / (25 * pi) * phi * phi * x),
                    1e-13);
        EXPECT_NEAR(tc.eta_bulk, eta0 * 256 / (5 * pi) * phi * phi * x, 1e-13);
        EXPECT_NEAR(tc.kappa,
                    kappa0 *
                        (std::pow(1 + 12 * phi * x / 5, 2) / x + 512 / (25 * pi) * phi * phi * x),
                    1e-12);
    }
}

TEST(GasModel, DiluteLimitAndScalingWithTemperature) {
    for (int d : {2, 3}) {
        const GasModel dense{d, 0.9, TransportModel::elastic_enskog};
        const GasModel dilute{d, 0.9, TransportModel::dilute};
        const double n = 1e-7;
        const auto a = dense.transport(n, 1.0), b = dilute.transport(n, 1.0);
        EXPECT_NEAR(a.eta / b.eta, 1.0, 1e-6);
        EXPECT_NEAR(a.kappa / b.kappa, 1.0, 1e-6);
        EXPECT_EQ(b.eta_bulk, 0.0);
        EXPECT_DOUBLE_EQ(dilute.reduced_pressure(0.3), 1.0);
        // eta, kappa ~ sqrt(T); zeta ~ n chi sqrt(T).
        const double n2 = number_density(d, 0.2);
        EXPECT_NEAR(dense.transport(n2, 4.0).eta / dense.transport(n2, 1.0).eta, 2.0, 1e-13);
        EXPECT_NEAR(dense.cooling_rate(n2, 4.0) / dense.cooling_rate(n2, 1.0), 2.0, 1e-13);
    }
}

TEST(GasModel, CompressibilityIsTheDensityDerivativeOfNPstar) {
    for (int d : {2, 3}) {
        const GasModel m{d, 0.7, TransportModel::elastic_enskog};
        for (double phi : {0.1, 0.4}) {
            const double h = 1e-6;
            const double fd = ((phi + h) * m.reduced_pressure(phi + h) -
                               (phi - h) * m.reduced_pressure(phi - h)) /
                              (2 * h);
            EXPECT_NEAR(m.compressibility(phi), fd, 1e-7);
        }
    }
}
