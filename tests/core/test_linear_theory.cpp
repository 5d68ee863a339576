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
