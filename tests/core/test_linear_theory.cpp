// The HCS linear theory: limits, the shear mode in closed form, and the closed-form thresholds
// of docs/physics.md section 5 against the numerical roots of the eigenvalues.

#include "granflow/linear_theory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace granflow;
using namespace granflow::physics;

TEST(LinearTheory, LongWavelengthLimitIsPlusGammaZeroAndMinusGammaZero) {
    for (int d : {2, 3})
        for (auto model : {TransportModel::elastic_enskog, TransportModel::garzo_dufty}) {
            const LinearTheory lt(GasModel{d, 0.8, model}, 0.2);
            auto z = lt.longitudinal_eigenvalues(0.0);
            std::vector<double> re;
            for (auto x : z) re.push_back(x.real());
            std::sort(re.begin(), re.end());
            const double g = lt.gamma0();
            const double sonine =
                model == TransportModel::garzo_dufty ? 1 + 3 * sonine_a2(d, 0.8) / 16 : 1;
            EXPECT_NEAR(g, physics::gamma0(d, 0.8) * sonine, 1e-14);
            EXPECT_NEAR(re[0], -g, 1e-12);
            EXPECT_NEAR(re[1], 0.0, 1e-12);
            EXPECT_NEAR(re[2], g, 1e-12);
            EXPECT_NEAR(lt.rates_at_q(0.0).shear, g, 1e-15);
            EXPECT_NEAR(lt.rates_at_q(0.0).heat, g, 1e-12);
        }
}

TEST(LinearTheory, ShearModeIsGammaZeroTimesOneMinusNuHatQSquared) {
    const LinearTheory lt(GasModel{2, 0.9, TransportModel::elastic_enskog}, 0.25);
    for (double q : {0.1, 0.7, 1.3})
        EXPECT_NEAR(lt.rates_at_q(q).shear, lt.gamma0() * (1 - lt.nu_hat() * q * q), 1e-14);
    EXPECT_NEAR(lt.q_perp_star(), 1 / std::sqrt(lt.nu_hat()), 1e-10);
}

TEST(LinearTheory, ClosedFormThresholdsAgreeWithEigenvalueRoots) {
    for (int d : {2, 3})
        for (double phi : {0.05, 0.25, 0.4})
            for (double alpha : {0.5, 0.9, 0.99})
                for (auto model : {TransportModel::elastic_enskog, TransportModel::garzo_dufty,
                                   TransportModel::dilute}) {
                    const LinearTheory lt(GasModel{d, alpha, model}, phi);
                    EXPECT_NEAR(lt.q_perp_star() / lt.q_perp_star_closed_form(), 1.0, 1e-10);
                    const auto qh = lt.q_heat_star(), qh_closed = lt.q_heat_star_closed_form();
                    ASSERT_TRUE(qh && qh_closed) << d << " " << phi << " " << alpha;
                    EXPECT_NEAR(*qh / *qh_closed, 1.0, 1e-9) << d << " " << phi << " " << alpha;
                    EXPECT_LT(*qh, lt.q_perp_star()); // q_H* < q_perp* (docs/physics.md section 5)
                }
}

TEST(LinearTheory, SoundModesAreStable) {
    const LinearTheory lt(GasModel{2, 0.9, TransportModel::elastic_enskog}, 0.25);
    for (double q = 0.05; q < 3.0; q += 0.05) {
        const auto r = lt.rates_at_q(q);
        EXPECT_LT(r.sound_plus.real(), 0.0) << q;
        EXPECT_LT(r.sound_minus.real(), 0.0) << q;
    }
}

TEST(LinearTheory, BoxOnsetAndTransitionTimes) {
    const LinearTheory lt(GasModel{2, 0.9, TransportModel::elastic_enskog}, 0.25);
    const auto b = lt.box(500.0);
    EXPECT_NEAR(b.q_m, 2 * 3.141592653589793 / 500 / std::sqrt(lt.gamma0()), 1e-14);
    ASSERT_TRUE(b.tau_perp && b.tau_heat);
    EXPECT_NEAR(*b.tau_perp, 1.0 / lt.rates_at_q(b.q_m).shear, 1e-12);
    EXPECT_NEAR(b.tau_transition, 500.0 * 500.0 / (64 * lt.nu_hat()), 1e-9);
    // A box below the shear threshold length has no unstable mode.
    const auto small = lt.box(2 * 3.141592653589793 /
                              (0.9 * lt.q_heat_star().value() * std::sqrt(lt.gamma0())) / 3);
    EXPECT_FALSE(small.tau_perp.has_value() && small.tau_heat.has_value());
}

// In the elastic limit the long-wavelength sound modes travel at the adiabatic sound speed of the
// equation of state, sqrt(C_n + (2/d) p*^2) sqrt(T/m) (GasModel::sound_speed_squared, used for
// the continuum's Mach number diagnosis): Im z = c k t0 to second order in k. (The HCS theory
// needs alpha < 1: at 1 - 1e-9 the cooling shifts Im z by (zeta/ck)^2 ~ 1e-10 relative.)
TEST(LinearTheory, SoundModesTravelAtTheAdiabaticSoundSpeed) {
    for (int d : {2, 3})
        for (double phi : {0.05, 0.25, 0.4}) {
            const granflow::physics::GasModel m{d, 1.0 - 1e-9,
                                                granflow::physics::TransportModel::elastic_enskog};
            const granflow::LinearTheory lt(m, phi);
            const double k = 1e-4;
            double im = 0.0;
            for (auto z : lt.longitudinal_eigenvalues(k)) im = std::max(im, z.imag());
            EXPECT_NEAR(im / (k * lt.mean_free_time()) / std::sqrt(m.sound_speed_squared(phi)), 1.0,
                        1e-6)
                << "d " << d << " phi " << phi;
        }
}

// The noisy linear theory's structure factors: the elastic gas stays at equilibrium (the
// noise is the one that holds it there); in the cooling gas the eigenbasis solution equals a
// direct fourth-order Runge-Kutta integration of dS/dtau = M S + S M^+ + Q, with M and Q built
// here from the coefficients as the header writes them; and the shear ratio tends to its
// stationary value k^2/(k^2 - k_perp^2) above threshold.
TEST(LinearTheory, NoisySpectraHoldEquilibriumAndMatchADirectIntegration) {
    using C = std::complex<double>;
    using Mat = std::array<std::array<C, 3>, 3>;
    const double phi = 0.25;
    // (The theory needs alpha < 1; at 1 - 1e-9 the departures are of order 1e-9 tau.)
    const LinearTheory elastic(GasModel{2, 1.0 - 1e-9, TransportModel::elastic_enskog}, phi);
    for (double k : {0.05, 0.2, 0.8}) {
        const auto s = elastic.noisy_spectra(k, 100.0);
        EXPECT_NEAR(s.nn, 1.0, 1e-6) << k;
        EXPECT_NEAR(s.par, 1.0, 1e-6) << k;
        EXPECT_NEAR(s.ee, 1.0, 1e-6) << k;
        EXPECT_NEAR(s.perp, 1.0, 1e-6) << k;
    }
    const GasModel cooling{2, 0.9, TransportModel::elastic_enskog};
    const LinearTheory lt(cooling, phi);
    const auto c = linear_coefficients(cooling, phi);
    GasModel el = cooling;
    el.alpha = 1.0;
    const auto ce = linear_coefficients(el, phi);
    const C I(0, 1);
    auto matrix = [&](const LinearCoefficients& q, double k) {
        const double kl = k * q.l0, k2 = k * k;
        Mat M{};
        M[0][1] = -I * kl;
        M[1][0] = -0.5 * I * kl * q.c_n;
        M[1][1] = 0.5 * q.zeta_star - q.nu_long * k2;
        M[1][2] = -0.5 * I * kl * q.p_star;
        M[2][0] = -(q.zeta_star * q.g_n + q.mu_term * k2);
        M[2][1] = -(2.0 / q.d) * q.p_star * I * kl;
        M[2][2] = -(0.5 * q.zeta_star + q.conduction * k2);
        return M;
    };
    auto mul = [](const Mat& A, const Mat& B) {
        Mat P{};
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                for (int l = 0; l < 3; ++l) P[i][j] += A[i][l] * B[l][j];
        return P;
    };
    auto adj = [](const Mat& A) {
        Mat P{};
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) P[i][j] = std::conj(A[j][i]);
        return P;
    };
    auto axpy = [](const Mat& A, double h, const Mat& B) {
        Mat P = A;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) P[i][j] += h * B[i][j];
        return P;
    };
    for (double k : {0.05, 0.2, 0.5}) {
        const Mat M = matrix(c, k), Me = matrix(ce, k), Ma = adj(M);
        Mat S{};
        S[0][0] = 1.0 / c.c_n;
        S[1][1] = 0.5;
        S[2][2] = 1.0; // 2/d
        const Mat Seq = S;
        Mat Q = axpy(mul(Me, Seq), 1.0, mul(Seq, adj(Me)));
        for (auto& row : Q)
            for (auto& x : row) x = -x;
        auto rhs = [&](const Mat& X) { return axpy(axpy(mul(M, X), 1.0, mul(X, Ma)), 1.0, Q); };
        const double tau = 40.0;
        const int steps = 20000;
        const double h = tau / steps;
        for (int n = 0; n < steps; ++n) {
            const Mat k1 = rhs(S), k2 = rhs(axpy(S, h / 2, k1)), k3 = rhs(axpy(S, h / 2, k2)),
                      k4 = rhs(axpy(S, h, k3));
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j)
                    S[i][j] += h / 6 * (k1[i][j] + 2.0 * k2[i][j] + 2.0 * k3[i][j] + k4[i][j]);
        }
        const auto s = lt.noisy_spectra(k, tau);
        EXPECT_NEAR(s.nn, S[0][0].real() / Seq[0][0].real(), 1e-8 * s.nn) << k;
        EXPECT_NEAR(s.par, S[1][1].real() / 0.5, 1e-8 * s.par) << k;
        EXPECT_NEAR(s.ee, S[2][2].real(), 1e-8 * s.ee) << k;
    }
    const double kp = lt.q_perp_star() * std::sqrt(lt.gamma0());
    const double k = 2.0 * kp;
    EXPECT_NEAR(lt.noisy_spectra(k, 2000.0).perp, k * k / (k * k - kp * kp), 1e-9);
    EXPECT_GT(lt.noisy_spectra(0.5 * kp, 40.0).perp, 1.0); // unstable: grows
}

// Scaled noise: the stationary spectra are linear in the noise, so an elastic gas driven by its
// own noise times s sits at s times equilibrium in every field, and the cooling gas's stationary
// shear ratio is s k^2/(k^2 - k_perp^2); scaling only the heat flux's noise leaves the shear
// ratio alone and moves the temperature more than the longitudinal velocity.
TEST(LinearTheory, ScaledNoiseScalesTheSpectraItDrives) {
    const double phi = 0.25;
    const LinearTheory elastic(GasModel{2, 1.0 - 1e-9, TransportModel::elastic_enskog}, phi);
    for (double k : {0.05, 0.3}) {
        const auto s = elastic.noisy_spectra(k, 1e6, {0.8, 0.8});
        EXPECT_NEAR(s.nn, 0.8, 1e-6) << k;
        EXPECT_NEAR(s.par, 0.8, 1e-6) << k;
        EXPECT_NEAR(s.ee, 0.8, 1e-6) << k;
        EXPECT_NEAR(s.perp, 0.8, 1e-6) << k;
    }
    const LinearTheory lt(GasModel{2, 0.9, TransportModel::garzo_dufty}, phi);
    const double kp = lt.q_perp_star() * std::sqrt(lt.gamma0()), k = 2.0 * kp;
    EXPECT_NEAR(lt.noisy_spectra(k, 2000.0, {0.7, 1.0}).perp, 0.7 * k * k / (k * k - kp * kp),
                1e-9);
    const auto base = lt.noisy_spectra(k, 2000.0), heat = lt.noisy_spectra(k, 2000.0, {1.0, 0.5});
    EXPECT_DOUBLE_EQ(heat.perp, base.perp);
    EXPECT_LT(heat.ee, base.ee);
    EXPECT_LT(base.ee - heat.ee, base.ee * 0.5 + 1e-12);
    EXPECT_GT((base.ee - heat.ee) / base.ee, (base.par - heat.par) / base.par);
}
