// The granflow program on periodic continuum scenes: outputs, bitwise restarts, noise starts
// with equilibrium statistics, fluctuating hydrodynamics, signals, starts from particle fields.

#include "cli.hpp"

#include "granflow/output.hpp"

#include "granflow/io/hdf5.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/physics/gas_model.hpp"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

using namespace granflow_test;

TEST(CliContinuum, ContinuumSceneWritesFieldsXdmfAndSummary) {
    const auto dir = scratch("continuum");
    const std::string text = R"([run]
kind = "continuum"
tau_end = 4.0
[system]
dimension = 2
L = 60.0
phi = 0.2
epsilon = 0.1
[continuum]
grid = 16
integrator = "imex3"
rtol = 1e-8
atol = 1e-14
[continuum.initial]
kind = "mode"
field = "uy"
wavevector = [1, 0]
amplitude = 0.01
[observables]
series_dtau = 1.0
fields_tau = [0.0, 4.0]
)";
    const auto scene = write_scene(dir, text);
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "out");
    for (const char* key :
         {"tau", "steps", "rhs_evaluations", "wall_seconds", "mass_drift", "momentum_drift"})
        EXPECT_TRUE(s.contains(key)) << key;
    EXPECT_NEAR(s["tau"].get<double>(), 4.0, 1e-9);
    // Mass and momentum exact to round-off (the projection after each step).
    EXPECT_LT(s["mass_drift"].get<double>(), 1e-12);
    EXPECT_LT(s["momentum_drift"].get<double>(), 1e-12);
    // Energy balance of docs/physics.md section 8 within the integrator's tolerance: the residual
    // scales with rtol (1.4e-7, 1.4e-9, 1.7e-11 at rtol 1e-6, 1e-8, 1e-10 for this scene).
    EXPECT_LT(s["energy_balance_residual"].get<double>(), 1e-7);
    EXPECT_TRUE(fs::exists(dir / "out" / "continuum.xdmf"));
    auto f = granflow::h5::File::open((dir / "out" / "continuum.h5").string());
    granflow::h5::Dims dims;
    f.root().group("fields/n").read_doubles("value", &dims);
    EXPECT_EQ(dims, (granflow::h5::Dims{2, 16, 16}));
    // A misspelt continuum key is refused; a run whose fields go non-finite stops with exit 1
    // and keeps what it wrote.
    std::string bad = text;
    bad.replace(bad.find("integrator"), 10, "integrater");
    EXPECT_EQ(
        run("run " + write_scene(dir, bad).string() + " --out " + (dir / "bad").string(), dir).code,
        2);
    std::string blowup = text;
    blowup.replace(blowup.find("field = \"uy\""), 12, "field = \"n\"");
    blowup.replace(blowup.find("amplitude = 0.01"), 16, "amplitude = 50.0");
    const auto fail =
        run("run " + write_scene(dir, blowup).string() + " --out " + (dir / "fail").string(), dir);
    EXPECT_EQ(fail.code, 1);
    EXPECT_NE(fail.err.find("continuum: stopped at tau ="), std::string::npos) << fail.err;
}

// Every frame is a restart: continuing from the middle frame reproduces the uninterrupted run's
// later frames bit for bit (noise initial state, ImEx steps with error control, threads = 1).
TEST(CliContinuum, ContinuumRestartContinuesBitwise) {
    const auto dir = scratch("continuum_restart");
    const std::string text = R"([run]
kind = "continuum"
tau_end = 30.0
[system]
dimension = 2
L = 120.0
phi = 0.25
epsilon = 0.1
seed = 5
[continuum]
grid = 32
integrator = "imex4"
rtol = 1e-6
[continuum.initial]
kind = "noise"
smoothing = 4.0
[observables]
series_dtau = 2.5
fields_tau = [0.0, 10.0, 20.0, 30.0]
)";
    const auto scene = write_scene(dir, text);
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "full").string(), dir).code, 0);
    const std::string from = (dir / "full" / "continuum.h5").string();
    const auto r =
        run("run " + scene.string() + " --out " + (dir / "cont").string() +
                " --set continuum.initial.kind=\"restart\"" + " --set continuum.initial.path=\"" +
                from + "\"" + " --set continuum.initial.frame=1",
            dir);
    ASSERT_EQ(r.code, 0) << r.err;
    auto a = granflow::h5::File::open(from);
    auto b = granflow::h5::File::open((dir / "cont" / "continuum.h5").string());
    // The continued run's frames 0, 1, 2 are the full run's frames 1, 2, 3.
    for (int k = 0; k < 3; ++k) {
        const auto sa =
            a.root().group("restart/frame_" + std::to_string(k + 1)).read_doubles("state");
        const auto sb = b.root().group("restart/frame_" + std::to_string(k)).read_doubles("state");
        ASSERT_EQ(sa.size(), sb.size());
        std::size_t differ = 0;
        for (std::size_t i = 0; i < sa.size(); ++i) differ += sa[i] != sb[i];
        EXPECT_EQ(differ, 0u) << "frame " << k;
    }
    const auto fa = summary(dir / "full"), fb = summary(dir / "cont");
    EXPECT_EQ(fa["steps"], fb["steps"]);
    EXPECT_EQ(fa["rhs_evaluations"], fb["rhs_evaluations"]);
    EXPECT_EQ(fa["tau_H"].get<double>(), fb["tau_H"].get<double>());
    // A scene whose dynamics differ from the file's is refused, naming the key.
    for (const std::string set : {"continuum.rtol=1e-7", "continuum.tc=0.1"}) {
        const auto bad = run("run " + scene.string() + " --out " + (dir / "bad").string() +
                                 " --set continuum.initial.kind=\"restart\"" +
                                 " --set continuum.initial.path=\"" + from + "\" --set " + set,
                             dir);
        EXPECT_EQ(bad.code, 2) << set;
        EXPECT_NE(bad.err.find(set.substr(0, set.find('='))), std::string::npos) << bad.err;
    }
    const auto missing =
        run("run " + scene.string() + " --out " + (dir / "bad").string() +
                " --set continuum.initial.kind=\"restart\"" + " --set continuum.initial.path=\"" +
                (dir / "nope.h5").string() + "\"",
            dir);
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("nope.h5"), std::string::npos) << missing.err;
}

// A restart may change the grid: the state is carried over spectrally, with the run's mass,
// momentum and energy. Refining (zero padding) and coarsening back recovers the coefficients
// of a and u exactly, and those of b up to its k = 0 mode (the energy's uniform factor);
// coarsening drops flow energy, which the heat takes (initial_regrid).
TEST(CliContinuum, RestartOntoAnotherGridKeepsTheResolvedModesAndTheEnergy) {
    const auto dir = scratch("continuum_regrid");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 8.0
[system]
dimension = 2
L = 120.0
phi = 0.25
epsilon = 0.1
seed = 5
[continuum]
grid = 32
integrator = "erk5"
rtol = 1e-5
[continuum.initial]
kind = "noise"
smoothing = 4.0
[observables]
series_dtau = 1.0
fields_tau = [0.0, 4.0, 8.0]
)");
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "g32").string(), dir).code, 0);
    auto restart = [&](const std::string& from, int grid, const std::string& out, int frame) {
        return run("run " + scene.string() + " --out " + (dir / out).string() +
                       " --set continuum.initial.kind=\"restart\" --set continuum.initial.path=\"" +
                       (dir / from / "continuum.h5").string() +
                       "\" --set continuum.initial.frame=" + std::to_string(frame) +
                       " --set continuum.grid=" + std::to_string(grid),
                   dir);
    };
    const auto up = restart("g32", 64, "g64", 1);
    ASSERT_EQ(up.code, 0) << up.err;
    const auto down = restart("g64", 32, "back", 0);
    ASSERT_EQ(down.code, 0) << down.err;
    const auto coarse = restart("g32", 16, "g16", 1);
    ASSERT_EQ(coarse.code, 0) << coarse.err;
    // continuum.grid = "auto" continues on the frame's own grid (the rule alone would give 16
    // cells here): a restart changes its grid only when the scene names one.
    const auto keep = run("run " + scene.string() + " --out " + (dir / "keep").string() +
                              " --set continuum.initial.kind=\"restart\" "
                              "--set continuum.initial.path=\"" +
                              (dir / "g64" / "continuum.h5").string() +
                              "\" --set continuum.initial.frame=0 --set continuum.grid=\"auto\"",
                          dir);
    ASSERT_EQ(keep.code, 0) << keep.err;
    EXPECT_EQ(summary(dir / "keep")["grid"].get<int>(), 64);
    EXPECT_NE(keep.err.find("continuum.grid = \"auto\": 64 cells"), std::string::npos) << keep.err;
    auto a = granflow::h5::File::open((dir / "g32" / "continuum.h5").string());
    auto b = granflow::h5::File::open((dir / "back" / "continuum.h5").string());
    const auto sa = a.root().group("restart/frame_1").read_doubles("state");
    const auto sb = b.root().group("restart/frame_0").read_doubles("state");
    ASSERT_EQ(sa.size(), sb.size());
    const std::size_t spec = 17 * 32, field = 2 * spec; // doubles per field
    double worst = 0, scale = 0;
    for (std::size_t i = 0; i < 4 * field; ++i) {
        if (i == 0 || i == 3 * field) continue; // the k = 0 modes of a (mass) and b (energy)
        worst = std::max(worst, std::abs(sa[i] - sb[i]));
        scale = std::max(scale, std::abs(sa[i]));
    }
    EXPECT_LT(worst, 1e-10 * scale) << worst << " of " << scale;
    // Each restart starts with the energy, mass and clock of the frame it came from.
    auto lnE = [&](const std::string& out) {
        auto f = granflow::h5::File::open((dir / out / "continuum.h5").string());
        return f.root().group("fields").read_doubles("ln_energy_ratio")[0];
    };
    const double lnE32 = a.root().group("fields").read_doubles("ln_energy_ratio")[1];
    for (const char* out : {"g64", "g16"}) EXPECT_NEAR(lnE(out), lnE32, 1e-12) << out;
    auto c = granflow::h5::File::open((dir / "g16" / "continuum.h5").string());
    auto g = c.root().group("initial_regrid");
    EXPECT_EQ(g.attribute_integer("from_grid"), 32);
    EXPECT_LT(g.attribute_double("flow_kept"), 1.0);
    EXPECT_GT(g.attribute_double("heat"), 0.0);
    const auto s16 = summary(dir / "g16"), s32 = summary(dir / "g32");
    EXPECT_EQ(s16["status"].get<std::string>(), "tau_end reached");
    // The booking carries over: each restart's energy balance starts where the frame's stood
    // (what the coarse grid's filter takes afterwards is its resolution's, as on any grid).
    auto balance = [&](granflow::h5::File& f, std::size_t k) {
        return f.root().group("observables/energy_balance").read_doubles("value")[k];
    };
    auto f64 = granflow::h5::File::open((dir / "g64" / "continuum.h5").string());
    const double b32 = balance(a, 4); // series point tau = 4
    EXPECT_NEAR(balance(c, 0), b32, 1e-12);
    EXPECT_NEAR(balance(f64, 0), b32, 1e-12);
    EXPECT_LT(std::abs(s16["mass_drift"].get<double>()), 1e-12);
    EXPECT_NEAR(s16["tau"].get<double>(), s32["tau"].get<double>(), 1e-9);
    // A frame whose state does not fit the grid its settings name is refused, naming the file.
    const auto fine = restart("g32", 30, "bad", 1);
    EXPECT_EQ(fine.code, 2);
    EXPECT_NE(fine.err.find("continuum.grid"), std::string::npos) << fine.err;
}

// Equilibrium noise as the spectra see it: S_nn = 1/C_n (elastic Enskog, Henderson chi) and
// S_par = S_perp = 1 in units of T_H, within the statistical error of ~2000 modes.
TEST(CliContinuum, ContinuumNoiseHasTheEquilibriumStructureFactors) {
    const auto dir = scratch("continuum_noise");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 0.01
[system]
dimension = 2
L = 300.0
phi = 0.25
epsilon = 0.1
seed = 9
[continuum]
grid = 96
[continuum.initial]
kind = "noise"
[observables]
fields_tau = [0.0]
)");
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "o").string(), dir).code, 0);
    auto f = granflow::h5::File::open((dir / "o" / "continuum.h5").string());
    const auto sp = f.root().group("spectra");
    const auto modes = sp.read_doubles("modes");
    auto mean = [&](const char* name) {
        const auto v = sp.group(name).read_doubles("value");
        double s = 0, w = 0;
        for (std::size_t b = 0; b < modes.size(); ++b) {
            s += modes[b] * v[b];
            w += modes[b];
        }
        return std::make_pair(s / w, 4.0 / std::sqrt(w / 2)); // value, 4 sigma
    };
    const granflow::physics::GasModel elastic{2, 1.0,
                                              granflow::physics::TransportModel::elastic_enskog};
    const double s0 = 1.0 / elastic.compressibility(0.25);
    const auto [nn, tol] = mean("nn");
    EXPECT_NEAR(nn / s0, 1.0, tol) << nn << " vs " << s0;
    EXPECT_NEAR(mean("par").first, 1.0, tol);
    EXPECT_NEAR(mean("perp").first, 1.0, tol);
}

namespace {
std::string fluctuating_scene(double alpha, double tau_end, const std::string& fields) {
    return R"([run]
kind = "continuum"
tau_end = )" +
           std::to_string(tau_end) +
           R"(
realisations = 8
[system]
dimension = 2
L = 400.0
phi = 0.25
alpha = )" +
           std::to_string(alpha) +
           R"(
seed = 21
[continuum]
grid = 32
fluctuating = true
fixed_step = 0.025
[continuum.initial]
kind = "noise"
[observables]
fields_tau = )" +
           fields + "\n";
}
// The fluctuating scene in another box (`side`: "L = ...") with fewer members, frames at 0
// and tau_end, run into dir/out.
auto run_fluctuating_variant(const fs::path& dir, double alpha, double tau_end,
                             const std::string& side, int members) {
    auto text = fluctuating_scene(alpha, tau_end, "[0.0, " + std::to_string(tau_end) + "]");
    text.replace(text.find("L = 400.0"), 9, side);
    text.replace(text.find("realisations = 8"), 16, "realisations = " + std::to_string(members));
    const auto scene = write_scene(dir, text);
    return run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
}
} // namespace

// Fluctuating hydrodynamics at alpha = 1 keeps the equilibrium statistics (docs/physics.md section
// 3): S_nn = 1/C_n and S_par = S_perp = 1 (in units of T) at every shell below k_max (the corner
// noise and the compact dissipation balance mode by mode), within four standard errors of an
// 8-member ensemble averaged over two frames.
TEST(CliContinuum, FluctuatingHydrodynamicsKeepsEquilibriumStatistics) {
    const auto dir = scratch("fluct_eq");
    const auto scene = write_scene(dir, fluctuating_scene(1.0, 20.0, "[0.0, 10.0, 20.0]"));
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto rows = ensemble_spectra(dir / "out" / "ensemble_continuum_spectra.csv");
    const granflow::physics::GasModel elastic{2, 1.0,
                                              granflow::physics::TransportModel::elastic_enskog};
    const double s0 = 1.0 / elastic.compressibility(0.25);
    // Shells 2-15, frames tau = 10 and 20.
    const auto mean = shell_means(rows, {10L, 20L});
    EXPECT_NEAR(mean.perp, 1.0, 4 * mean.perp_err);
    EXPECT_NEAR(mean.nn, s0, 4 * mean.nn_err) << "1/C_n = " << s0;
    // Energy. The random fluxes create none: the uniform temperature factors that remove the
    // second-order rest of their local exchange sum to |ln c| < 1e-3 over the run (measured
    // 1.5-5.8e-5; 1.0e-3 when the Ito term leaves out the share of db's variance that the
    // fields' Nyquist modes drop). What is left of the balance is the deterministic step's:
    // 1.2-4.1e-7 by tau = 20 here with its energy-keeping form (4.1-9.0e-4 in the
    // pseudo-spectral form, 3.0-3.5e-3 before the corner noise).
    for (int m = 0; m < 8; ++m) {
        char member[8];
        std::snprintf(member, sizeof member, "r%03d", m);
        const auto s = summary(dir / "out" / member);
        EXPECT_LT(std::abs(s["noise_energy_correction"].get<double>()), 1e-3) << member;
        EXPECT_LT(s["energy_balance_residual"].get<double>(), 1e-5) << member;
    }
}

// The energy over tau = 100 at alpha = 1 with 30 particles per cell (32^2 cells of 9.7 sigma):
// within 1e-3 of its start (measured 1.5e-7 and 7e-7, with 7.3e-4 returned to the heat from
// the tendencies' missing Nyquist modes: without that return -6.2e-4, and -1.8e-2 at 10 per
// cell, docs/physics.md).
TEST(CliContinuum, FluctuatingRunKeepsItsEnergyAtThirtyParticlesPerCell) {
    const auto dir = scratch("fluct_energy");
    const auto r = run_fluctuating_variant(dir, 1.0, 100.0, "L = 311.0", 2);
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* member : {"r000", "r001"}) {
        const auto s = summary(dir / "out" / member);
        EXPECT_LT(std::abs(s["ln_energy_ratio"].get<double>()), 1e-3) << member;
        // What the two uniform factors did: the Nyquist return (7.3e-4) and the random
        // fluxes' second-order rest (2e-5 to 1.2e-4), the discretisation's own error here.
        EXPECT_LT(std::abs(s["nyquist_energy_correction"].get<double>()), 2e-3) << member;
        EXPECT_LT(std::abs(s["noise_energy_correction"].get<double>()), 1e-3) << member;
    }
}

// A fluctuating run's frame continued deterministic (continuum.initial.kind = "continuum": the
// same gas, other dynamics), its cells' noise removed by the subtraction filter. In this
// equilibrium (alpha = 1) state the velocity is all noise, which the filter's model of a
// fluctuating continuum's noise (n V_c = 50 particles per cell) predicts: the flow energy over
// it, averaged over 4 members (one scatters by about 6 %); subtraction takes at most the noise
// from each shell, and the energy carries over (the first series point, 0.01 tau on, within
// the step's drift). A restart (the same dynamics) of that frame is refused, as is another gas.
TEST(CliContinuum, FluctuatingFrameContinuesDeterministicWithItsNoiseRemoved) {
    const auto dir = scratch("fluct_continue");
    auto text = fluctuating_scene(1.0, 2.0, "[0.0, 2.0]");
    text.replace(text.find("realisations = 8"), 16, "realisations = 4");
    const auto scene = write_scene(dir, text);
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "fl").string(), dir).code, 0);
    const auto det = dir / "det.toml";
    std::ofstream(det) << R"([run]
kind = "continuum"
tau_end = 2.5
[system]
dimension = 2
L = 400.0
phi = 0.25
alpha = 1.0
seed = 21
[continuum]
grid = 32
[continuum.initial]
kind = "continuum"
path = "x.h5"
frame = 1
filter = "subtraction"
[observables]
fields_tau = [2.5]
)";
    auto series = [](const fs::path& file) {
        auto f = granflow::h5::File::open(file.string());
        auto g = f.root().group("observables").group("ln_energy_ratio");
        return std::make_pair(g.read_doubles("tau"), g.read_doubles("value"));
    };
    double ratio = 0.0;
    for (const char* member : {"r000", "r001", "r002", "r003"}) {
        const auto source = dir / "fl" / member / "continuum.h5";
        const auto out = dir / "det" / member;
        const auto r = run("run " + det.string() + " --out " + out.string() +
                               " --set continuum.initial.path=\\\"" + source.string() + "\\\"",
                           dir);
        ASSERT_EQ(r.code, 0) << r.err;
        const auto h = summary(out)["handover"];
        EXPECT_EQ(h["filter"], "subtraction");
        ratio += h["flow_energy"].get<double>() / h["flow_noise"].get<double>() / 4;
        auto f = granflow::h5::File::open((out / "continuum.h5").string());
        auto g = f.root().group("initial_smoothing");
        const auto removed = g.read_doubles("flow_energy_removed");
        const auto noise = g.read_doubles("flow_noise");
        for (std::size_t m = 0; m < removed.size(); ++m)
            EXPECT_LE(removed[m], noise[m] * (1 + 1e-12)) << member << " shell " << m + 1;
        const auto [tau_fl, e_fl] = series(source);
        const auto [tau_det, e_det] = series(out / "continuum.h5");
        ASSERT_FALSE(e_fl.empty());
        ASSERT_FALSE(e_det.empty());
        EXPECT_NEAR(tau_det.front(), tau_fl.back(), 0.02);
        EXPECT_NEAR(e_det.front(), e_fl.back(), 1e-4) << member;
    }
    EXPECT_NEAR(ratio, 1.0, 0.06);
    const std::string first = " --set continuum.initial.path=\\\"" +
                              (dir / "fl" / "r000" / "continuum.h5").string() + "\\\"";
    expect_refused("run " + det.string() + " --out " + (dir / "restart").string() + first +
                       " --set continuum.initial.kind=restart --set "
                       "continuum.initial.filter=gaussian",
                   dir, "continuum.filter_order"); // the first key whose dynamics differ
    expect_refused("run " + det.string() + " --out " + (dir / "other_gas").string() + first +
                       " --set system.L=401",
                   dir, "system.L");
}

// Below the particle numbers per cell that fluctuating hydrodynamics holds at, a run that stops
// says why: 32^2 cells of 3.75 sigma hold about 4.5 disks each, and fields that rough take the
// state out of the step's reach within tens of tau (at 10 per cell runs reach tau = 100).
TEST(CliContinuum, FluctuatingRunWithTooFewParticlesPerCellSaysSo) {
    const auto dir = scratch("fluct_few");
    const auto r = run_fluctuating_variant(dir, 1.0, 20.0, "L = 120.0", 1);
    EXPECT_NE(r.code, 0);
    // The summary gives the clock of the last good state (not of the state that broke down).
    const auto s = summary(dir / "out");
    ASSERT_TRUE(s["tau"].is_number()) << s.dump();
    EXPECT_GT(s["tau"].get<double>(), 0.0);
    EXPECT_LT(s["tau"].get<double>(), 20.0);
    EXPECT_NE(r.err.find("particles per cell are too few for fluctuating hydrodynamics"),
              std::string::npos)
        << r.err;
}

// In the cooling gas (alpha = 0.975, where the shear threshold k_perp = 0.130 lies at shell
// 8.2 of this box) the noise keeps S_perp above threshold at the noisy linear theory's
// S_eq [k^2 - k_perp^2 e^{2 z_perp tau}]/(k^2 - k_perp^2) (docs/physics.md section 5), which
// saturates above S_eq, where the deterministic solver decays as e^{2 z_perp tau}.
TEST(CliContinuum, FluctuatingTransverseSpectrumSaturatesAsTheNoisyLinearTheory) {
    const auto dir = scratch("fluct_cool");
    const auto scene = write_scene(dir, fluctuating_scene(0.975, 60.0, "[0.0, 60.0]"));
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "noisy").string(), dir).code, 0);
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "det").string() +
                      " --set continuum.fluctuating=false --set continuum.integrator=\"erk3\"" +
                      // Grid-scale noise is not resolved: the shock viscosity would act on it
                      // everywhere (and speed up the filter's energy loss past 10 %).
                      " --set continuum.shock_viscosity=0" +
                      " --set continuum.fixed_step=0.0 --set run.realisations=2",
                  dir)
                  .code,
              0);
    const auto noisy = ensemble_spectra(dir / "noisy" / "ensemble_continuum_spectra.csv");
    const auto det = ensemble_spectra(dir / "det" / "ensemble_continuum_spectra.csv");
    const granflow::LinearTheory lt(
        granflow::physics::GasModel{2, 0.975, granflow::physics::TransportModel::elastic_enskog},
        0.25);
    const double kp = lt.q_perp_star() * std::sqrt(lt.gamma0()), tau = 60.0;
    for (std::size_t m = 9; m <= 12; ++m) {
        const double k = 2 * std::numbers::pi * m / 400.0;
        const double decay = std::exp(2 * lt.shear_rate(k) * tau);
        const double theory = (k * k - kp * kp * decay) / (k * k - kp * kp);
        const auto& n = noisy.at(60)[m - 1];
        const auto& d0 = det.at(0)[m - 1];
        const auto& d1 = det.at(60)[m - 1];
        EXPECT_NEAR(n[1], theory, 4 * n[2]) << "shell " << m;
        EXPECT_GT(n[1], 1.0) << "shell " << m;                   // saturates above S_eq
        EXPECT_LT(d1[1] / d0[1], 0.5 * theory) << "shell " << m; // deterministic: decays
    }
}

// The continuum stops on a signal after the step it arrives in, even when the next output is
// far away, and writes complete outputs up to its last output.
TEST(CliContinuum, ContinuumInterruptStopsPromptly) {
    const auto dir = scratch("interrupt_continuum");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 100000.0
[system]
dimension = 2
L = 200.0
phi = 0.25
epsilon = 0.1
[continuum]
grid = 64
[continuum.initial]
kind = "noise"
smoothing = 8.0
[observables]
series_dtau = 50000.0
fields_tau = [0.0]
)");
    const auto t0 = std::chrono::steady_clock::now();
    const std::string cmd = "sh -c '" + std::string(GRANFLOW_EXE) + " run " + scene.string() +
                            " --out " + (dir / "out").string() + " --quiet > /dev/null 2> " +
                            (dir / "err.txt").string() +
                            " & pid=$!; sleep 1.5; kill -TERM $pid; wait $pid'";
    const int status = std::system(cmd.c_str());
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(WEXITSTATUS(status), 130);
    EXPECT_LT(wall, 10.0); // not the hours to the next series point
    // One line saying so, and nothing of ARKODE's own ("step postprocessing routine failed").
    std::ifstream err_in(dir / "err.txt");
    std::stringstream err;
    err << err_in.rdbuf();
    EXPECT_EQ(lines(err.str()), 1u) << err.str();
    EXPECT_NE(err.str().find("interrupted"), std::string::npos) << err.str();
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["status"].get<std::string>(), "interrupted by a signal");
    EXPECT_TRUE(fs::exists(dir / "out" / "continuum.h5"));
    expect_no_temporaries(dir / "out");
}

TEST(CliContinuum, ContinuumStartsFromTheParticlesCoarseGrainedFields) {
    const auto dir = scratch("coupled");
    const auto particles = write_scene(dir, R"([run]
tau_end = 6.0
[system]
dimension = 2
N = 2000
L = 80.0
epsilon = 0.1
[particles]
equilibration = 2.0
[observables]
fields_tau = [6.0]
fields_grid = 16
fields_kernel = "cic"
)");
    ASSERT_EQ(run("run " + particles.string() + " --out " + (dir / "p").string(), dir).code, 0);
    const std::string continuum = std::string(R"([run]
kind = "continuum"
tau_end = 10.0
[system]
dimension = 2
N = 2000
L = 80.0
epsilon = 0.1
[continuum]
grid = 16
[continuum.initial]
kind = "file"
smoothing = 4.0
path = ")") + (dir / "p" / "particles.h5").string() +
                                  R"("
[observables]
series_dtau = 1.0
fields_tau = [6.0, 10.0]
)";
    std::ofstream(dir / "c.toml") << continuum;
    const auto r = run("run " + (dir / "c.toml").string() + " --out " + (dir / "c").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "c");
    EXPECT_NEAR(s["tau"].get<double>(), 10.0, 1e-9); // the clock continued from the particles' 6
    EXPECT_LT(s["mass_drift"].get<double>(), 1e-12);
    // The filter works on the hand-over's grid-scale roughness; its energy is booked, and the
    // balance with it holds to the integrator's tolerance, well below the filter's share.
    const double booked = s["energy_balance_residual"].get<double>(),
                 filtered = s["filter_energy"].get<double>();
    EXPECT_LT(booked, 0.1 * std::abs(filtered)) << booked << " vs the filter's " << filtered;
    EXPECT_LT(booked, 1e-5) << booked;
    auto f = granflow::h5::File::open((dir / "c" / "continuum.h5").string());
    const auto taus = f.root().group("fields").read_doubles("tau");
    ASSERT_EQ(taus.size(), 2u);
    EXPECT_NEAR(taus[0], 6.0, 1e-12);
    // The continuum's first density frame is the (smoothed) particle density: same mean.
    granflow::h5::Dims dims;
    const auto n = f.root().group("fields/n").read_doubles("value", &dims);
    double mean = 0;
    for (std::size_t i = 0; i < 256; ++i) mean += n[i] / 256;
    EXPECT_NEAR(mean, 2000.0 / (80.0 * 80.0), 1e-12);
    // Energy continues from the particles' E/E(0): exactly the same at the hand-over (what
    // the smoothing takes from grid-scale motion goes back as heat), then falling.
    auto pf = granflow::h5::File::open((dir / "p" / "particles.h5").string());
    const double lnE_p = pf.root().group("fields").read_doubles("ln_energy_ratio")[0];
    const auto lnE_c = f.root().group("fields").read_doubles("ln_energy_ratio");
    EXPECT_NEAR(lnE_c[0], lnE_p, 1e-12) << lnE_c[0] << " vs " << lnE_p;
    // Real time continues from the particles' too.
    EXPECT_DOUBLE_EQ(f.root().group("fields").read_doubles("time")[0],
                     pf.root().group("fields").read_doubles("time")[0]);
    EXPECT_LT(lnE_c[1], lnE_c[0]);
    // One analysis for both representations of the same state: a continuum started without
    // smoothing holds the particles' fields except the Nyquist modes (31 of the 256 modes of
    // this 16^2 grid, at most 12% of the variance of white noise), so at the hand-over its
    // energy agrees exactly and its density contrast lies between sqrt(225/256) = 0.9375 and
    // 1 times the particles'.
    ASSERT_EQ(run("run " + (dir / "c.toml").string() + " --out " + (dir / "c0").string() +
                      " --set continuum.initial.smoothing=0 --set run.tau_end=6.5 --set "
                      "observables.fields_tau=[6.0]",
                  dir)
                  .code,
              0);
    const auto jp =
        nlohmann::json::parse(run_stdout("analyze " + (dir / "p" / "particles.h5").string() +
                                             " --json --out " + (dir / "ap").string(),
                                         dir));
    const auto jc =
        nlohmann::json::parse(run_stdout("analyze " + (dir / "c0" / "continuum.h5").string() +
                                             " --tau 6 --json --out " + (dir / "ac").string(),
                                         dir));
    ASSERT_EQ(jp["frames"].size(), 1u);
    ASSERT_EQ(jc["frames"].size(), 1u);
    const auto &fp = jp["frames"][0], &fc = jc["frames"][0];
    for (const char* key :
         {"tau", "energy_ratio", "haff_ratio", "xi", "shear_fraction", "density_contrast"}) {
        EXPECT_TRUE(fp.contains(key)) << key;
        EXPECT_TRUE(fc.contains(key)) << key;
    }
    EXPECT_NEAR(fc["energy_ratio"].get<double>() / fp["energy_ratio"].get<double>(), 1.0, 1e-10);
    EXPECT_NEAR(fc["tau"].get<double>(), 6.0, 1e-12);
    const double ratio =
        fc["density_contrast"].get<double>() / fp["density_contrast"].get<double>();
    EXPECT_GT(ratio, 0.9375);
    EXPECT_LT(ratio, 1.0 + 1e-9);
    for (const char* out :
         {"analysis.h5", "analysis.csv", "correlations.csv", "spectra.csv", "density_pdf.csv"})
        EXPECT_TRUE(fs::exists(dir / "ap" / out)) << out;
    const auto missing = run("analyze " + (dir / "nothing.h5").string(), dir);
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("nothing.h5"), std::string::npos) << missing.err;
    // A continuum grid that divides the file's starts from the block average of its cells
    // (analysis::block_average): the same mean density and energy, and the same density field
    // up to the modes the continuum's grid drops (its Nyquist modes: 15 of 64 on 8^2).
    ASSERT_EQ(run("run " + (dir / "c.toml").string() + " --out " + (dir / "c8").string() +
                      " --set continuum.grid=8 --set continuum.initial.smoothing=0 --set "
                      "run.tau_end=6.5 --set observables.fields_tau=[6.0]",
                  dir)
                  .code,
              0);
    {
        auto f8 = granflow::h5::File::open((dir / "c8" / "continuum.h5").string());
        const auto n8 = f8.root().group("fields/n").read_doubles("value");
        const auto n16 = pf.root().group("fields/n").read_doubles("value");
        ASSERT_EQ(n8.size(), 64u);
        std::vector<double> block(64, 0.0);
        for (std::size_t y = 0; y < 16; ++y)
            for (std::size_t x = 0; x < 16; ++x) block[(y / 2) * 8 + x / 2] += n16[y * 16 + x] / 4;
        double m8 = 0, mb = 0;
        for (std::size_t i = 0; i < 64; ++i) {
            m8 += n8[i] / 64;
            mb += block[i] / 64;
        }
        EXPECT_NEAR(m8 / mb, 1.0, 1e-12);
        double cov = 0, v8 = 0, vb = 0;
        for (std::size_t i = 0; i < 64; ++i) {
            cov += (n8[i] - m8) * (block[i] - mb);
            v8 += (n8[i] - m8) * (n8[i] - m8);
            vb += (block[i] - mb) * (block[i] - mb);
        }
        EXPECT_GT(cov / std::sqrt(v8 * vb), 0.8);
        EXPECT_NEAR(f8.root().group("fields").read_doubles("ln_energy_ratio")[0], lnE_p, 1e-12);
    }
    // "auto" takes the rule's grid or the nearest finer one the file's divides: the rule wants
    // cells of at most 8 sigma (12 cells here), and of 16's divisors only 16 is that fine.
    const auto automatic =
        run("run " + (dir / "c.toml").string() + " --out " + (dir / "cauto").string() +
                " --set continuum.grid=\"auto\" --set run.tau_end=6.5 --set "
                "observables.fields_tau=[6.0]",
            dir);
    ASSERT_EQ(automatic.code, 0) << automatic.err;
    EXPECT_EQ(summary(dir / "cauto")["grid"].get<int>(), 16);
    EXPECT_NE(automatic.err.find("one the file's divides"), std::string::npos) << automatic.err;
    // A grid that neither matches nor divides the file's is refused, naming the key.
    const auto bad = run("run " + (dir / "c.toml").string() + " --out " + (dir / "bad").string() +
                             " --set continuum.grid=32",
                         dir);
    EXPECT_EQ(bad.code, 2);
    EXPECT_NE(bad.err.find("continuum.grid"), std::string::npos) << bad.err;
}

namespace {
// Every continuum.h5 and summary.json in `out` opens and reads: nothing half-written.
void expect_readable_output(const fs::path& out) {
    const auto s = summary(out); // throws if missing or half-written
    EXPECT_TRUE(s.contains("tau")) << out;
    auto f = granflow::h5::File::open((out / "continuum.h5").string());
    EXPECT_FALSE(f.root().group("observables/tau_H").read_doubles("value").empty()) << out;
}
} // namespace

// A run killed (SIGKILL) at any instant, or stopped by SIGTERM, never loses the last complete
// output of its --out: it stays in OUT or, while a new run is under way, in OUT.previous; a
// SIGTERM'd run puts its partial outputs in OUT.partial and gives OUT back; the next run
// cleans up what the killed ones left (temporaries of dead processes). A restart whose source
// lies inside its --out is refused: the run would replace the file it continues.
TEST(CliContinuum, KilledRunsKeepTheLastCompleteOutput) {
    const auto dir = scratch("kill_outputs");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 6.0
[system]
dimension = 2
L = 100.0
phi = 0.25
epsilon = 0.1
[continuum]
grid = 32
[continuum.initial]
kind = "noise"
smoothing = 6.0
[observables]
series_dtau = 0.5
fields_tau = [0.0, 2.0, 4.0, 6.0]
)");
    const auto out = dir / "out";
    const std::string base = std::string(GRANFLOW_EXE) + " run " + scene.string() + " --out " +
                             out.string() + " --quiet";
    ASSERT_EQ(std::system((base + " > /dev/null 2>&1").c_str()), 0);
    ASSERT_TRUE(granflow::complete_output(out));
    const double tau_complete = summary(out)["tau"].get<double>();
    // Longer runs killed at different moments: while creating, writing frames, finishing.
    for (const char* delay : {"0.05", "0.2", "0.4", "0.8", "1.5"}) {
        const std::string cmd = "timeout -s KILL " + std::string(delay) + " " + base +
                                " --set run.tau_end=400 --set observables.fields_tau=[0.0,1.0,2.0,"
                                "3.0,4.0,400.0] > /dev/null 2>&1";
        (void)std::system(cmd.c_str());
        fs::path previous = out;
        previous += ".previous";
        const fs::path kept = granflow::complete_output(out) ? out : previous;
        ASSERT_TRUE(granflow::complete_output(kept)) << "killed after " << delay << " s";
        expect_readable_output(kept);
        EXPECT_DOUBLE_EQ(summary(kept)["tau"].get<double>(), tau_complete);
    }
    // SIGTERM: exit 130, OUT is the previous complete output, the partial one beside it.
    const std::string term = "sh -c '" + base +
                             " --set run.tau_end=400 > /dev/null 2>&1 & pid=$!; sleep 1.0; kill "
                             "-TERM $pid; wait $pid'";
    EXPECT_EQ(WEXITSTATUS(std::system(term.c_str())), 130);
    ASSERT_TRUE(granflow::complete_output(out));
    EXPECT_DOUBLE_EQ(summary(out)["tau"].get<double>(), tau_complete);
    fs::path partial = out;
    partial += ".partial";
    EXPECT_EQ(summary(partial)["status"].get<std::string>(), "interrupted by a signal");
    expect_readable_output(partial);
    // A run to its end replaces OUT and leaves nothing else behind.
    ASSERT_EQ(std::system((base + " --set run.tau_end=4 --set observables.fields_tau=[0.0,4.0] > "
                                  "/dev/null 2>&1")
                              .c_str()),
              0);
    EXPECT_NEAR(summary(out)["tau"].get<double>(), 4.0, 1e-9);
    fs::path previous = out;
    previous += ".previous";
    EXPECT_FALSE(fs::exists(previous));
    expect_no_temporaries(out);
    // Restarting from a frame inside --out itself is refused before anything is touched.
    expect_refused("run " + scene.string() + " --out " + out.string() +
                       " --set continuum.initial.kind=\"restart\" --set continuum.initial.path=\"" +
                       (out / "continuum.h5").string() + "\"",
                   dir, "continuum.initial.path");
    EXPECT_NEAR(summary(out)["tau"].get<double>(), 4.0, 1e-9);
}

// The spectral filter's energy is booked: on noise smoothed over 3 sigma (0.8 cell) it changes the
// energy by about 2e-3 of E(0) within five collisions while the booked balance stays below 2e-5.
// A run whose filter passes continuum.max_energy_error stops saying so; without the booking
// the same run stops on its broken balance.
TEST(CliContinuum, FilterEnergyIsBookedAndAFilterThatTakesTooMuchStopsTheRun) {
    const auto dir = scratch("filter_energy");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 5.0
[system]
dimension = 2
L = 120.0
phi = 0.25
epsilon = 0.1
seed = 5
[continuum]
grid = 32
integrator = "erk5"
rtol = 1e-6
[continuum.initial]
kind = "noise"
amplitude = 1.0
smoothing = 3.0
[observables]
series_dtau = 0.5
fields_tau = [5.0]
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "a").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "a");
    const double filtered = s["filter_energy"].get<double>(),
                 booked = s["energy_balance_residual"].get<double>();
    EXPECT_GT(std::abs(filtered), 5e-4) << filtered;
    EXPECT_LT(booked, 0.05 * std::abs(filtered)) << booked << " vs the filter's " << filtered;
    auto f = granflow::h5::File::open((dir / "a" / "continuum.h5").string());
    const auto series = f.root().group("observables/filter_energy").read_doubles("value");
    EXPECT_EQ(series.front(), 0.0);
    EXPECT_DOUBLE_EQ(series.back(), filtered);
    const std::string tight = " --set continuum.max_energy_error=1e-4";
    const auto stopped =
        run("run " + scene.string() + " --out " + (dir / "b").string() + tight, dir);
    EXPECT_NE(stopped.code, 0);
    EXPECT_NE(stopped.err.find("the spectral filter has taken"), std::string::npos) << stopped.err;
    EXPECT_NE(stopped.err.find("continuum.max_energy_error"), std::string::npos) << stopped.err;
    const auto unbooked = run("run " + scene.string() + " --out " + (dir / "c").string() + tight +
                                  " --set continuum.book_filter=false",
                              dir);
    EXPECT_NE(unbooked.code, 0);
    EXPECT_NE(unbooked.err.find("energy balance broken"), std::string::npos) << unbooked.err;
    EXPECT_FALSE(summary(dir / "c").contains("filter_energy"));
}

// Values that once crashed, hung or ran silently: each is refused at once, exit 2, one line
// naming the key, before any output is written (the audit's cases, one per class).
TEST(CliContinuum, ValuesThatCannotFinishOrMeanNothingAreRefused) {
    const auto dir = scratch("limits");
    const auto continuum = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 2.0
[system]
dimension = 2
L = 100.0
phi = 0.25
epsilon = 0.1
[continuum]
grid = 16
)");
    const fs::path particles = dir / "p.toml";
    std::ofstream(particles) << kTiny;
    const fs::path coupled = dir / "c.toml";
    std::ofstream(coupled) << R"([run]
kind = "coupled"
tau_end = 4.0
[system]
dimension = 2
N = 2000
L = 80.0
epsilon = 0.1
[coupling]
tau_0 = 1.0
[continuum]
grid = 16
)";
    struct Case {
        const fs::path* scene;
        std::string set, key;
    };
    const std::vector<Case> cases = {
        // crashes
        {&particles, "system.L=inf", "system.L"},
        {&coupled, "system.L=inf", "system.L"},
        {&continuum, "continuum.threads=100000", "continuum.threads"},
        // a variable-coefficient implicit split without an implicit part, or an unknown split
        {&continuum, "continuum.implicit=\"variable\" --set continuum.integrator=\"erk5\"",
         "continuum.implicit"},
        {&continuum, "continuum.implicit=\"newton\"", "continuum.implicit"},
        // schedules and steps that cannot finish
        {&particles, "observables.series_dtau=1e-300", "observables.series_dtau"},
        {&continuum, "observables.series_dtau=1e-300", "observables.series_dtau"},
        {&coupled, "observables.series_dtau=1e-300", "observables.series_dtau"},
        {&particles, "particles.equilibration=1e9", "particles.equilibration"},
        {&particles, "observables.fields_grid=8192", "observables.fields_grid"},
        {&particles, "observables.fields_grid=1000", "observables.fields_grid"},
        {&particles, "observables.fields_grid=15", "observables.fields_grid"},
        {&particles, "run.tau_end=inf", "run.tau_end"},
        {&continuum, "run.tau_end=inf", "run.tau_end"},
        {&continuum, "continuum.fixed_step=1e-300", "continuum.fixed_step"},
        {&coupled, "system.N=2", "continuum.grid"},
        // accepted silently before
        {&continuum, "system.phi=0.9", "system.phi"},
        {&continuum, "system.L=1 --set continuum.grid=16", "continuum.grid"},
        {&continuum, "system.L=1e300", "system.L"},
        {&continuum, "continuum.rtol=1e-300", "continuum.rtol"},
        {&continuum, "continuum.rtol=10", "continuum.rtol"},
        {&continuum, "continuum.filter_order=1e9", "continuum.filter_order"},
        {&continuum, "continuum.initial.kind=\"mode\" --set continuum.initial.wavevector=[1.5,0]",
         "continuum.initial.wavevector"},
        {&continuum, "continuum.initial.kind=\"mode\" --set continuum.initial.wavevector=[1000,0]",
         "continuum.initial.wavevector"},
        {&continuum,
         "continuum.initial.kind=\"restart\" --set continuum.initial.path=\"x.h5\" --set "
         "continuum.initial.frame=-7",
         "continuum.initial.frame"},
        {&coupled, "system.epsilon=0", "system.epsilon"},
        {&particles, "system.phi=1e-10", "system.phi"},
        // the cluster closure
        {&continuum, "continuum.shock_viscosity=-1", "continuum.shock_viscosity"},
        {&continuum, "continuum.packing_pressure=-1", "continuum.packing_pressure"},
        {&continuum, "continuum.packing_onset=0.95", "continuum.packing_onset"},
        {&continuum, "continuum.packing_onset=0.2", "continuum.packing_onset"},
        {&continuum, "continuum.packing_limit=1.5", "continuum.packing_limit"},
        {&continuum, "continuum.dense_viscosity=\"fitted\"", "continuum.dense_viscosity"},
        {&continuum, "continuum.dense_viscosity=\"measured\" --set system.dimension=3",
         "continuum.dense_viscosity"},
        {&continuum, "continuum.equations=\"linearised\" --set continuum.shock_viscosity=10",
         "continuum.shock_viscosity"},
        {&continuum, "continuum.equations=\"linearised\" --set continuum.packing_pressure=10",
         "continuum.packing_pressure"},
        {&continuum, "continuum.knudsen_limit=0.1", "continuum.knudsen_limit"},
        {&continuum, "continuum.equations=\"linearised\" --set continuum.knudsen_limit=1",
         "continuum.knudsen_limit"},
        {&continuum,
         "continuum.fluctuating=true --set continuum.fixed_step=0.01 --set "
         "continuum.shock_viscosity=1",
         "continuum.shock_viscosity"},
        {&continuum,
         "continuum.fluctuating=true --set continuum.fixed_step=0.01 --set "
         "continuum.fluctuating_rhs=\"padded\"",
         "continuum.fluctuating_rhs"},
        {&continuum, "continuum.fluctuating_rhs=\"spectral\"", "continuum.fluctuating_rhs"},
        // the granular noise: only where it was measured
        {&continuum, "continuum.noise=\"granular\"", "continuum.noise"},
        {&continuum,
         "continuum.fluctuating=true --set continuum.fixed_step=0.01 --set "
         "continuum.noise=\"brey\"",
         "continuum.noise"},
        {&continuum,
         "continuum.fluctuating=true --set continuum.fixed_step=0.01 --set "
         "continuum.noise=\"granular\" --set system.epsilon=0.5",
         "continuum.noise"},
        // the hand-over's filter
        {&continuum, "continuum.initial.filter=\"median\"", "continuum.initial.filter"},
        {&continuum, "continuum.initial.filter=\"wiener\"", "continuum.initial.filter"},
        {&coupled, "coupling.filter=\"wiener \"", "coupling.filter"},
        {&coupled, "coupling.filter=\"subtraction\" --set coupling.smoothing=2",
         "coupling.smoothing"},
        {&coupled, "coupling.filter=\"wiener\" --set coupling.keep_unstable=true",
         "coupling.keep_unstable"},
    };
    for (const auto& c : cases) {
        const auto out = dir / "out";
        fs::remove_all(out);
        const auto t0 = std::chrono::steady_clock::now();
        const auto r =
            run("run " + c.scene->string() + " --out " + out.string() + " --set " + c.set, dir);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        EXPECT_EQ(r.code, 2) << c.set << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1u) << c.set << ": " << r.err;
        EXPECT_NE(r.err.find(c.key), std::string::npos) << c.set << ": " << r.err;
        EXPECT_LT(seconds, 5.0) << c.set; // at once (well under a second here)
        EXPECT_FALSE(fs::exists(out)) << c.set;
    }
    // A coupled run interrupted in its particle phase exits 130 (not 1 with "missing group
    // /fields") and hands nothing over.
    const std::string cmd = "sh -c '" + std::string(GRANFLOW_EXE) + " run " + coupled.string() +
                            " --out " + (dir / "coupled").string() +
                            " --quiet --set run.tau_end=100000 --set coupling.tau_0=99999 "
                            "> /dev/null 2>&1 & pid=$!; sleep 1.0; kill -TERM $pid; wait $pid'";
    EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 130);
    EXPECT_FALSE(fs::exists(dir / "coupled" / "continuum"));
    // A 3D noise start needs no wavevector (the 2D default was checked in 3D before).
    const auto r = run("run " + continuum.string() + " --out " + (dir / "noise3d").string() +
                           " --set system.dimension=3 --set system.L=40 --set run.tau_end=0.5" +
                           " --set continuum.shock_viscosity=0", // unresolved grid-scale noise
                       dir);
    EXPECT_EQ(r.code, 0) << r.err;
}

// The cluster closure (docs/physics.md section 4, "The clustered state") carries a clustering
// scene through: the small.toml gas on 8-sigma cells, which without it stops (clusters packed
// beyond close packing, or an energy balance broken at the fronts) near tau = 150-190, runs
// to tau = 400 with its mass to round-off and its energy balance, the packed phase's stored
// energy included, within 1e-4.
TEST(CliContinuum, ClusterClosureCarriesAClusteringRunThrough) {
    const auto dir = scratch("closure");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 400.0
[system]
dimension = 2
L = 253.0
phi = 0.245
epsilon = 0.1
seed = 3
[continuum]
grid = 32
integrator = "erk5"
rtol = 1e-4
[continuum.initial]
kind = "noise"
amplitude = 1.0
smoothing = 8.0
[observables]
series_dtau = 5.0
)");
    const auto with = dir / "with";
    const auto r = run("run " + scene.string() + " --out " + with.string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(with);
    EXPECT_EQ(s["status"], "tau_end reached");
    EXPECT_LT(s["mass_drift"].get<double>(), 1e-12);
    EXPECT_LT(s["energy_balance_residual"].get<double>(), 1e-4);
    // Without it the same run stops, with its one-line message naming tau.
    const auto without = run("run " + scene.string() + " --out " + (dir / "without").string() +
                                 " --set continuum.shock_viscosity=0 --set "
                                 "continuum.packing_pressure=0",
                             dir);
    EXPECT_EQ(without.code, 1) << without.err;
    EXPECT_NE(without.err.find("stopped at tau = "), std::string::npos) << without.err;
    EXPECT_EQ(lines(without.err), 1u) << without.err;
}
