// The particles' shear viscosity from decaying transverse modes (shear_mode.hpp): Enskog's (Gass')
// where the molecular-chaos assumption holds, and the continuum's measured dense-liquid factor
// (physics::measured_viscosity_factor) where it does not. Each point is a mean over independent
// runs; the comparison allows 4 standard errors.

#include "shear_mode.hpp"

#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

using namespace granflow;

namespace {
particle::ShearModeEnsemble viscosity_over_enskog(double phi, int runs) {
    particle::ShearModeOptions o;
    o.phi = phi;
    const auto r = particle::measure_shear_mode_ensemble(o, runs);
    EXPECT_LT(r.max_heating, 1.2) << phi; // the modes' energy, U^2/2, is a small share of T
    return r;
}
} // namespace

TEST(ViscosityValidation, EnskogHoldsInTheModeratelyDenseGas) {
    for (double phi : {0.1, 0.4}) {
        const auto r = viscosity_over_enskog(phi, 16);
        EXPECT_LT(r.ratio_standard_error, 0.05) << phi; // a test that can tell 10 % apart
        EXPECT_NEAR(r.ratio, 1.0, 4 * r.ratio_standard_error) << phi;
    }
}

TEST(ViscosityValidation, DenseLiquidMatchesTheContinuumsMeasuredFactor) {
    for (double phi : {0.65, 0.7}) {
        const auto r = viscosity_over_enskog(phi, 12);
        const double f = physics::measured_viscosity_factor(phi);
        EXPECT_LT(r.ratio_standard_error, 0.06 * f) << phi;
        EXPECT_NEAR(r.ratio, f, 4 * r.ratio_standard_error) << phi;
        EXPECT_GT(r.ratio, 1.0 + 4 * r.ratio_standard_error)
            << phi; // and Enskog does not hold there
    }
}
