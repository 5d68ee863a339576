// Fluctuating hydrodynamics at the fewest particles per cell it is used at (10): an alpha = 1
// ensemble keeps its energy over tau = 100 and the equilibrium spectra S_perp = 1 and
// S_nn = 1/C_n (Henderson's equation of state), the issue's targets for the exact parts
// (docs/physics.md section 4). About a minute and a half on two cores.

#include "cli/cli.hpp"
#include "granflow/physics/gas_model.hpp"

#include <cmath>
#include <cstdio>

using namespace granflow_test;

TEST(FluctuationValidation, TenParticlesPerCellKeepTheEnergyAndTheEquilibriumSpectra) {
    const auto dir = scratch("fluct_ten");
    // 32^2 cells of 5.6 sigma at phi = 0.25: 9.96 disks per cell.
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 100.0
realisations = 8
[system]
dimension = 2
L = 179.0
phi = 0.25
alpha = 1.0
seed = 21
[continuum]
grid = 32
fluctuating = true
fixed_step = 0.0125
[continuum.initial]
kind = "noise"
[observables]
fields_tau = [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    for (int m = 0; m < 8; ++m) {
        char member[8];
        std::snprintf(member, sizeof member, "r%03d", m);
        const auto s = summary(dir / "out" / member);
        EXPECT_LT(std::abs(s["ln_energy_ratio"].get<double>()), 1e-3) << member;
        // The uniform factors' sizes, the discretisation's own error at this roughness
        // (measured at a step of 0.025: the Nyquist return 2.8-3.0e-2, the random fluxes' rest
        // within 5e-3).
        EXPECT_LT(std::abs(s["nyquist_energy_correction"].get<double>()), 0.04) << member;
        EXPECT_LT(std::abs(s["noise_energy_correction"].get<double>()), 0.01) << member;
    }
    // Shells 2-15, frames tau = 20 .. 100: the mean and its standard error.
    const auto rows = ensemble_spectra(dir / "out" / "ensemble_continuum_spectra.csv");
    const granflow::physics::GasModel elastic{2, 1.0,
                                              granflow::physics::TransportModel::elastic_enskog};
    const double s0 = 1.0 / elastic.compressibility(0.25);
    const auto mean = shell_means(rows, {20L, 40L, 60L, 80L, 100L});
    EXPECT_NEAR(mean.perp, 1.0, 4 * mean.perp_err);
    EXPECT_NEAR(mean.nn, s0, 4 * mean.nn_err) << "1/C_n = " << s0;
    std::printf("S_perp %.4f +- %.4f, S_nn %.4f +- %.4f (1/C_n = %.4f)\n", mean.perp, mean.perp_err,
                mean.nn, mean.nn_err, s0);
}
