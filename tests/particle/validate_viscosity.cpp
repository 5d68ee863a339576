// The particles' shear viscosity from decaying transverse modes (shear_mode.hpp): Enskog's (Gass')
// where the molecular-chaos assumption holds, and the continuum's measured dense-liquid factor
// (physics::measured_viscosity_factor) where it does not. Each point is a mean over independent
// runs; the comparison allows 4 standard errors.

#include "shear_mode.hpp"

#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace granflow;

namespace {
struct Mean {
    double mean, standard_error;
};
Mean viscosity_over_enskog(double phi, int runs) {
    std::vector<double> r;
    for (int s = 1; s <= runs; ++s) {
        particle::ShearModeOptions o;
        o.phi = phi;
        o.seed = static_cast<std::uint64_t>(s);
        const auto d = particle::measure_shear_mode_decay(o);
        EXPECT_LT(d.heating, 1.2) << phi; // the modes' energy, U^2/2, is a small share of T
        r.push_back(d.nu / d.nu_enskog);
    }
    double m = 0, v = 0;
    for (double x : r) m += x / runs;
    for (double x : r) v += (x - m) * (x - m) / (runs - 1);
    return {m, std::sqrt(v / runs)};
}
} // namespace

TEST(ViscosityValidation, EnskogHoldsInTheModeratelyDenseGas) {
    for (double phi : {0.1, 0.4}) {
        const auto r = viscosity_over_enskog(phi, 16);
        EXPECT_LT(r.standard_error, 0.05) << phi; // a test that can tell 10 % apart
        EXPECT_NEAR(r.mean, 1.0, 4 * r.standard_error) << phi;
    }
}

TEST(ViscosityValidation, DenseLiquidMatchesTheContinuumsMeasuredFactor) {
    for (double phi : {0.65, 0.7}) {
        const auto r = viscosity_over_enskog(phi, 12);
        const double f = physics::measured_viscosity_factor(phi);
        EXPECT_LT(r.standard_error, 0.06 * f) << phi;
        EXPECT_NEAR(r.mean, f, 4 * r.standard_error) << phi;
        EXPECT_GT(r.mean, 1.0 + 4 * r.standard_error) << phi; // and Enskog does not hold there
    }
}
