// Transport coefficients against the forms quoted in docs/physics.md section 4, written out here
// independently of the d-dimensional code in gas_model.hpp.

#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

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

TEST(GasModel, GarzoDuftyAtAlphaOneIsElasticEnskog) {
    for (int d : {2, 3}) {
        const GasModel gd{d, 1.0, TransportModel::garzo_dufty};
        const GasModel el{d, 1.0, TransportModel::elastic_enskog};
        for (double phi : {0.01, 0.2, 0.45}) {
            const double n = number_density(d, phi), T = 1.7;
            const auto a = gd.transport(n, T), b = el.transport(n, T);
            EXPECT_NEAR(a.eta / b.eta, 1.0, 1e-13) << d << " " << phi;
            EXPECT_NEAR(a.eta_bulk / b.eta_bulk, 1.0, 1e-13);
            EXPECT_NEAR(a.kappa / b.kappa, 1.0, 1e-13);
            EXPECT_NEAR(a.mu, 0.0, 1e-15);
        }
    }
}

// The 3D specialisation as published (the GD_99 kinetic-theory option of MFIX), written in the
// paper's c = 2 a2 and with phi d ln chi/d phi in mu: an independent transcription of d = 3.
TEST(GasModel, GarzoDuftyThreeDimensionalForm) {
    for (double alpha : {0.5, 0.8, 0.95})
        for (double phi : {0.05, 0.3}) {
            const GasModel gd{3, alpha, TransportModel::garzo_dufty};
            const double e = alpha, x = contact_value(3, phi), T = 0.6;
            const double L = phi * contact_value_log_derivative(3, phi); // phi d ln chi/d phi
            const double n = number_density(3, phi);
            const double eta0 = 5.0 / 16.0 * std::sqrt(T / pi), kappa0 = 15.0 / 4.0 * eta0;
            const double c = 32 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e));
            const double p = 1 + 2 * (1 + e) * phi * x;
            const double zeta = 5.0 / 12.0 * x * (1 - e * e) * (1 + 3 * c / 32);
            const double nu_eta = x * (1 - 0.25 * (1 - e) * (1 - e)) * (1 - c / 64);
            const double gamma = 4.0 / 5.0 * 32 / pi * phi * phi * x * (1 + e) * (1 - c / 32);
            const double eta_k =
                (1 - 2.0 / 5.0 * (1 + e) * (1 - 3 * e) * phi * x) / (nu_eta - 0.5 * zeta);
            const double eta = eta_k * (1 + 4.0 / 5.0 * phi * x * (1 + e)) + 3.0 / 5.0 * gamma;
            const double nu_k =
                x / 3 * (1 + e) * (1 + 33.0 / 16.0 * (1 - e) + (19 - 3 * e) / 1024 * c);
            const double kappa_k = 2.0 / 3.0 *
                                   (1 + 0.5 * (1 + p) * c +
                                    3.0 / 5.0 * phi * x * (1 + e) * (1 + e) *
                                        (2 * e - 1 + (0.5 * (1 + e) - 5 / (3 * (1 + e))) * c)) /
                                   (nu_k - 2 * zeta);
            const double kappa = kappa_k * (1 + 6.0 / 5.0 * phi * x * (1 + e)) +
                                 256.0 / 25.0 * phi * phi / pi * x * (1 + e) * (1 + 7.0 / 32 * c);
            const double mu_k =
                2 *
                ((1 + L) * zeta * kappa_k + (p / 3 + 2.0 / 3.0 * phi * (1 + e) * x * (1 + L)) * c -
                 4.0 / 5.0 * phi * x * (1 + L / 2) * (1 + e) *
                     (e * (1 - e) + 0.25 * (4.0 / 3.0 + e * (1 - e)) * c)) /
                (2 * nu_k - 3 * zeta);
            const double mu = mu_k * (1 + 6.0 / 5.0 * phi * x * (1 + e));
            const auto tc = gd.transport(n, T);
            EXPECT_NEAR(tc.eta / (eta0 * eta), 1.0, 1e-13) << alpha << " " << phi;
            EXPECT_NEAR(tc.eta_bulk / (eta0 * gamma), 1.0, 1e-13);
            EXPECT_NEAR(tc.kappa / (kappa0 * kappa), 1.0, 1e-13);
            EXPECT_NEAR(tc.mu / (T * kappa0 / n * mu), 1.0, 1e-12);
            // zeta = nu0 zeta* with nu0 = n T/eta0.
            EXPECT_NEAR(gd.cooling_rate(n, T) / (n * T / eta0 * zeta), 1.0, 1e-13);
        }
}

// Low density: the Boltzmann results of Brey, Dufty, Kim and Santos (PRE 58, 4638, 1998) in d
// dimensions, eta* = 1/(nu_eta* - zeta*/2), kappa* = (d-1)/d (1 + 2 a2)/(nu_k* - 2 zeta*),
// mu* = 2 zeta*/(2 nu_k* - 3 zeta*) [kappa* + (d-1) a2/(d zeta*)].
TEST(GasModel, GarzoDuftyDiluteLimit) {
    for (int d : {2, 3})
        for (double e : {0.6, 0.9}) {
            const GasModel gd{d, e, TransportModel::garzo_dufty};
            const double a2 = sonine_a2(d, e), dd = d, phi = 1e-9, T = 1.0;
            const double zeta = (dd + 2) / (4 * dd) * (1 - e * e) * (1 + 3 * a2 / 16);
            const double nu_eta = 3 / (4 * dd) * (1 - e + 2 * dd / 3) * (1 + e) * (1 - a2 / 32);
            const double nu_k = (1 + e) / dd *
                                ((dd - 1) / 2 + 3.0 / 16 * (dd + 8) * (1 - e) +
                                 (4 + 5 * dd - 3 * (4 - dd) * e) / 512 * a2);
            const double eta = 1 / (nu_eta - zeta / 2);
            const double kappa = (dd - 1) / dd * (1 + 2 * a2) / (nu_k - 2 * zeta);
            const double mu =
                2 * zeta / (2 * nu_k - 3 * zeta) * (kappa + (dd - 1) * a2 / (dd * zeta));
            const double n = number_density(d, phi);
            const double eta0 = gd.eta0(T), kappa0 = dd * (dd + 2) / (2 * (dd - 1)) * eta0;
            const auto tc = gd.transport(n, T);
            EXPECT_NEAR(tc.eta / (eta0 * eta), 1.0, 1e-7) << d << " " << e;
            EXPECT_NEAR(tc.kappa / (kappa0 * kappa), 1.0, 1e-7);
            EXPECT_NEAR(tc.mu * n / (T * kappa0 * mu), 1.0, 1e-7);
        }
}

TEST(GasModel, GarzoDuftyCoefficientsStayPositiveForEveryAlpha) {
    for (int d : {2, 3})
        for (double e = 0.02; e <= 1.0; e += 0.02)
            for (double phi : {0.0, 0.2, 0.5}) {
                const GasModel gd{d, e, TransportModel::garzo_dufty};
                const auto tc = gd.transport(number_density(d, std::max(phi, 1e-12)), 1.0);
                EXPECT_GT(tc.eta, 0.0) << d << " " << e << " " << phi;
                EXPECT_GT(tc.kappa, 0.0) << d << " " << e << " " << phi;
                EXPECT_TRUE(std::isfinite(tc.mu));
            }
}

// Torquato's contact value: the fluid branch below freezing, continuous at phi_f, a pole at
// random close packing; g_n and the compressibility follow it (finite differences).
TEST(GasModel, TorquatoContactValueHasItsPoleAtRandomClosePacking) {
    for (int d : {2, 3}) {
        GasModel m{d, 0.9, TransportModel::elastic_enskog};
        m.close_packing = true;
        const double pf = torquato_freezing(d), pc = torquato_close_packing(d);
        EXPECT_DOUBLE_EQ(m.chi(0.5 * pf), contact_value(d, 0.5 * pf));
        EXPECT_NEAR(m.chi(pf + 1e-12) / m.chi(pf - 1e-12), 1.0, 1e-9);
        EXPECT_NEAR(m.chi(pc - 1e-4) * 1e-4, contact_value(d, pf) * (pc - pf), 1e-12);
        for (double phi : {0.3 * pc, 0.5 * (pf + pc)}) {
            const double h = 1e-7;
            const double fd = (std::log(m.chi(phi + h)) - std::log(m.chi(phi - h))) / (2 * h);
            EXPECT_NEAR(m.g_n(phi), 1 + phi * fd, 1e-6);
            const double cn = ((phi + h) * m.reduced_pressure(phi + h) -
                               (phi - h) * m.reduced_pressure(phi - h)) /
                              (2 * h);
            EXPECT_NEAR(m.compressibility(phi) / cn, 1.0, 1e-6);
        }
    }
}

// The solver's block kernel (GasModel::local_block, what both continuum solvers evaluate at
// every point) against the reference functions (chi, p*, transport) for every transport
// model, both contact values, both dimensions, several alpha, densities below and above
// Torquato's freezing point: they must be the same physics, to round-off.
TEST(GasModel, SolverBlockAgreesWithTheReferenceFunctions) {
    for (int d : {2, 3})
        for (auto model :
             {TransportModel::elastic_enskog, TransportModel::garzo_dufty, TransportModel::dilute})
            for (bool torquato : {false, true})
                for (double alpha : {1.0, 0.9, 0.5}) {
                    GasModel m{d, alpha, model};
                    m.close_packing = torquato;
                    m.measured_viscosity = d == 2 && alpha == 0.9; // the 2D dense factor too
                    std::vector<double> phi;
                    for (double f = 0.01; f < torquato_close_packing(d) - 0.01; f += 0.013)
                        phi.push_back(f);
                    const std::size_t n = phi.size();
                    std::vector<double> chi(n), p(n), eta(n), eta_b(n), kappa(n), mu(n);
                    m.local_block(
                        m.transport_constants(), phi.data(), n,
                        {chi.data(), p.data(), eta.data(), eta_b.data(), kappa.data(), mu.data()});
                    for (std::size_t i = 0; i < n; ++i) {
                        const double nd = number_density(d, phi[i]);
                        const auto ref = m.transport(nd, 1.0);
                        const auto where = ::testing::Message()
                                           << "d=" << d << " model=" << to_string(model)
                                           << " torquato=" << torquato << " alpha=" << alpha
                                           << " phi=" << phi[i];
                        EXPECT_NEAR(chi[i], m.chi(phi[i]), 1e-13 * m.chi(phi[i])) << where;
                        EXPECT_NEAR(p[i], m.reduced_pressure(phi[i]),
                                    1e-13 * m.reduced_pressure(phi[i]))
                            << where;
                        EXPECT_NEAR(eta[i], ref.eta, 1e-12 * ref.eta) << where;
                        EXPECT_NEAR(eta_b[i], ref.eta_bulk, 1e-12 * ref.eta_bulk + 1e-300) << where;
                        EXPECT_NEAR(kappa[i], ref.kappa, 1e-12 * ref.kappa) << where;
                        EXPECT_NEAR(mu[i], ref.mu, 1e-12 * std::abs(ref.mu) + 1e-300) << where;
                    }
                }
}

// One cooling rate per model: the continuum's per-collision decay is zeta/omega of its model
// (2 gamma0 for elastic Enskog and the dilute gas, 2 gamma0 (1 + 3 a2/16) for Garzo-Dufty),
// and the particles' HCS rate adds the collision frequency's Sonine factor (1 - a2/16).
TEST(GasModel, CoolingRatesPerCollision) {
    for (int d : {2, 3})
        for (double alpha : {0.95, 0.9, 0.6}) {
            const double g0 = (1 - alpha * alpha) / (2.0 * d), a2 = sonine_a2(d, alpha);
            EXPECT_NEAR((GasModel{d, alpha, TransportModel::elastic_enskog}.decay_per_collision()),
                        2 * g0, 1e-15);
            EXPECT_NEAR((GasModel{d, alpha, TransportModel::dilute}.decay_per_collision()), 2 * g0,
                        1e-15);
            EXPECT_NEAR((GasModel{d, alpha, TransportModel::garzo_dufty}.decay_per_collision()),
                        2 * g0 * (1 + 3 * a2 / 16), 1e-15);
            EXPECT_NEAR(hcs_decay_per_collision(d, alpha),
                        2 * g0 * (1 + 3 * a2 / 16) / (1 - a2 / 16), 1e-15);
        }
}

// continuum.dense_viscosity = "measured": the shear viscosity is Enskog's times the particles'
// factor, which is 1 up to phi = 0.5, passes through every measured point, rises monotonically
// and is held at its 0.70 value beyond; nothing else of the model moves.
TEST(GasModel, MeasuredDenseViscosityFactor) {
    EXPECT_EQ(measured_viscosity_factor(0.25), 1.0);
    EXPECT_EQ(measured_viscosity_factor(0.5), 1.0);
    for (const auto& [phi, f] : kMeasuredViscosity2D)
        EXPECT_NEAR(measured_viscosity_factor(phi), f, 1e-14 * f) << phi;
    EXPECT_NEAR(measured_viscosity_factor(0.625), std::sqrt(1.09 * 1.34), 1e-12);
    EXPECT_EQ(measured_viscosity_factor(0.83), 3.5);
    double last = 1.0;
    for (double phi = 0.3; phi < 0.9; phi += 0.001) {
        const double f = measured_viscosity_factor(phi);
        EXPECT_GE(f, last) << phi;
        last = f;
    }
    for (const auto& [phi, f] : kMeasuredViscosity2D) { // continuous across every node
        EXPECT_NEAR(measured_viscosity_factor(phi - 1e-9), f, 1e-6 * f) << phi;
        EXPECT_NEAR(measured_viscosity_factor(phi + 1e-9), f, 1e-6 * f) << phi;
    }
    GasModel enskog{2, 0.9, TransportModel::elastic_enskog}, measured = enskog;
    measured.measured_viscosity = true;
    for (double phi : {0.1, 0.25, 0.5, 0.55, 0.66, 0.7, 0.85}) {
        const double n = number_density(2, phi);
        const auto a = enskog.transport(n, 1.7), b = measured.transport(n, 1.7);
        EXPECT_NEAR(b.eta / a.eta, measured_viscosity_factor(phi), 1e-14) << phi;
        EXPECT_EQ(b.eta_bulk, a.eta_bulk);
        EXPECT_EQ(b.kappa, a.kappa);
        EXPECT_EQ(measured.reduced_pressure(phi), enskog.reduced_pressure(phi));
    }
}
