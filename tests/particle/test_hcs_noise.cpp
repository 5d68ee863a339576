// The HCS noise measurement (hcs_noise.hpp): in an elastic gas every scaled mode sits at
// equipartition and the noise ratio is the transverse variance itself; in a cooling gas the
// measured cooling rate is Garzo and Dufty's, the transverse variance rises above equipartition
// and the viscosity from the mode's decay, nu k^2 = lambda + zeta/2, is near theirs.

#include "hcs_noise.hpp"

#include "granflow/linear_theory.hpp"
#include "granflow/physics/gas_model.hpp"
#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granflow;

TEST(HcsNoise, ElasticModesSitAtEquipartition) {
    particle::HcsNoiseOptions o;
    o.n = 60;
    o.alpha = 1.0;
    o.length = 4000.0;
    o.relax = 50.0;
    const auto e = particle::measure_hcs_noise_ensemble(o, 4);
    EXPECT_LT(e.s_perp_se, 0.03); // a test that can tell 10 % apart
    EXPECT_NEAR(e.mean.s_perp, 1.0, 4 * e.s_perp_se);
    EXPECT_NEAR(e.mean.s_par, 1.0, 4 * e.s_par_se);
    EXPECT_NEAR(e.mean.s_tt, 1.0, 4 * e.s_tt_se);
    EXPECT_LT(std::abs(e.mean.zeta), 1e-12); // no cooling: r is S_perp
    EXPECT_NEAR(e.mean.ratio, e.mean.s_perp, 1e-12);
    EXPECT_GT(e.mean.lambda, 0.0);
}

TEST(HcsNoise, CoolingGasCoolsAtGarzoDuftysRateAndItsShearModeIsEnhanced) {
    const double alpha = 0.9, phi = 0.245;
    const physics::GasModel gd{2, alpha, physics::TransportModel::garzo_dufty};
    const auto c = linear_coefficients(gd, phi);
    particle::HcsNoiseOptions o;
    o.n = 74; // k = 1.6 k_perp* of the theory
    o.alpha = alpha;
    o.phi = phi;
    o.length = 4000.0;
    o.relax = 100.0;
    const auto e = particle::measure_hcs_noise_ensemble(o, 4);
    // zeta per collision per particle against zeta* per Enskog collision time.
    EXPECT_NEAR(e.mean.zeta, c.zeta_star, 0.02 * c.zeta_star);
    EXPECT_GT(e.mean.s_perp, 1.0 + 4 * e.s_perp_se);
    const double n = physics::number_density(2, phi);
    const double nu_gd = gd.transport(n, 1.0).eta / n;
    EXPECT_NEAR(e.mean.nu, nu_gd, 0.1 * nu_gd);
    EXPECT_GT(e.mean.ratio, 0.8);
    EXPECT_LT(e.mean.ratio, 1.25);
}

// A run whose length is not a whole number of samples ends after its last whole sample (it
// used to loop for ever on the remainder), with as many samples as fit.
TEST(HcsNoise, LengthThatIsNoWholeNumberOfSamplesEnds) {
    particle::HcsNoiseOptions o;
    o.n = 60;
    o.alpha = 0.9;
    o.length = 300.0 + 0.3 * o.sample;
    o.relax = 10.0;
    const auto h = particle::measure_hcs_noise(o);
    EXPECT_GT(h.zeta, 0.0);
    EXPECT_GT(h.lambda, 0.0);
}

TEST(HcsNoise, RefusesOptionsOutOfRange) {
    particle::HcsNoiseOptions o;
    o.alpha = 1.2;
    EXPECT_THROW(particle::measure_hcs_noise(o), std::invalid_argument);
    o.alpha = 0.9;
    o.length = 1.0;
    EXPECT_THROW(particle::measure_hcs_noise(o), std::invalid_argument);
}
