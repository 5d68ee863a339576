// The continuum's granular noise (physics::measured_stress_noise_ratio) against a fresh
// measurement by the particles (hcs_noise.hpp) in the dilute gas at alpha = 0.8, where the
// Landau-Lifshitz noise does not hold: other seeds than the table's, 4 standard errors.

#include "hcs_noise.hpp"

#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

using namespace granflow;

TEST(NoiseValidation, DiluteCoolingGasNoiseMatchesTheContinuumsTable) {
    particle::HcsNoiseOptions o;
    o.n = 211; // k = 1.6 k_perp* of Garzo-Dufty's theory, as in the table
    o.phi = 0.05;
    o.alpha = 0.8;
    o.length = 20000.0;
    o.seed = 101;
    const auto e = particle::measure_hcs_noise_ensemble(o, 4);
    const double table = physics::measured_stress_noise_ratio(0.8, 0.05);
    EXPECT_LT(e.ratio_se, 0.02); // a test that can tell the 13 % apart
    EXPECT_NEAR(e.mean.ratio, table, 4 * e.ratio_se);
    EXPECT_GT(e.mean.ratio, 1.0 + 4 * e.ratio_se); // not the Landau-Lifshitz noise
}
