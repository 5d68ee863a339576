// The continuum's granular noise (physics::measured_stress_noise_ratio) against the particles
// twice: a fresh measurement in a stable box, with other seeds than the table's, and the
// stable transverse shells of a box of 10^4 disks in the linear regime, which the table was not
// measured in (docs/physics.md, "The cooling gas's noise").

#include "hcs_noise.hpp"

#include "cli/cli.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

using namespace granflow;
using namespace granflow_test;

// The dilute gas at alpha = 0.8, where the Landau-Lifshitz noise does not hold (4 standard
// errors).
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

// 10186 disks in L = 400 (phi = 0.05, alpha = 0.9), 32 realisations to tau = 40: each shell of
// S_perp grows from the particles' own tau = 0 spectrum by the noisy linear theory's ratio
// (Garzo-Dufty). Over the stable shells (k > 1.3 k_perp*) the particles sit on the theory with
// the granular noise (measured 0.991 +- 0.012) and 6 % above it with the Landau-Lifshitz noise
// (1.065 +- 0.013). About 40 s on two cores.
TEST(NoiseValidation, LargeBoxStableShellsFollowTheGranularNoise) {
    const auto dir = scratch("noise_shells");
    const auto scene = write_scene(dir, R"([run]
kind = "particles"
tau_end = 40.0
realisations = 32
[system]
dimension = 2
N = 10186
L = 400.0
epsilon = 0.1
seed = 1
[particles]
equilibration = 10.0
[observables]
series_dtau = 5.0
fields_tau = [0.0, 40.0]
fields_grid = 32
fields_kernel = "cic"
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto rows = ensemble_spectra(dir / "out" / "ensemble_particles_spectra.csv");
    const double phi = 10186 * std::numbers::pi / 4 / (400.0 * 400.0);
    const physics::GasModel gd{2, 0.9, physics::TransportModel::garzo_dufty};
    const LinearTheory lt(gd, phi);
    const double kp = lt.q_perp_star() * std::sqrt(lt.gamma0());
    const NoiseScale granular{physics::measured_stress_noise_ratio(0.9, phi), 1.0};
    ASSERT_GT(granular.stress, 1.05); // the dilute gas's: a ratio the test can see
    // Weighted means of particles over theory across the stable shells.
    double w_sum = 0.0, ll = 0.0, gr = 0.0;
    const auto& s0 = rows.at(0L);
    const auto& s1 = rows.at(40L);
    for (std::size_t m = 0; m < s1.size(); ++m) {
        const double k = s1[m][0];
        if (k < 1.3 * kp) continue;
        const double t_ll = s0[m][1] * lt.noisy_spectra(k, 40.0).perp;
        const double t_gr = s0[m][1] * lt.noisy_spectra(k, 40.0, granular).perp;
        const double err = std::hypot(s1[m][2], s0[m][2] * t_ll / s0[m][1]) / t_ll;
        const double w = 1.0 / (err * err);
        w_sum += w;
        ll += w * s1[m][1] / t_ll;
        gr += w * s1[m][1] / t_gr;
    }
    ASSERT_GT(w_sum, 0.0);
    ll /= w_sum;
    gr /= w_sum;
    const double se = 1.0 / std::sqrt(w_sum);
    std::printf("stable shells, particles over theory: Landau-Lifshitz %.4f, granular %.4f "
                "(+- %.4f)\n",
                ll, gr, se);
    EXPECT_LT(se, 0.02);
    EXPECT_NEAR(gr, 1.0, 3 * se);
    EXPECT_GT(ll, 1.0 + 3 * se);
}
