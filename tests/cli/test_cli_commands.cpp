// The granflow commands that combine runs: dispersion, coupled runs with their comparison,
// ensembles against the linear theory, the speed-accuracy trade.

#include "cli.hpp"

#include "granflow/analysis/field_file.hpp"
#include "granflow/analysis/frame_analysis.hpp"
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
#include <iterator>
#include <map>
#include <numbers>
#include <sstream>

using namespace granflow_test;

TEST(CliCommands, DispersionPrintsJsonWithThresholdsAndBoxTimes) {
    const auto dir = scratch("dispersion");
    const std::string cmd =
        std::string(GRANFLOW_EXE) +
        " dispersion --dim 2 --phi 0.25 --alpha 0.9 --L 500 --json --no-plot --out " +
        (dir / "d").string() + " > " + (dir / "out.json").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream in(dir / "out.json");
    const auto j = nlohmann::json::parse(in);
    for (const char* key : {"gamma0", "nu_hat", "l0", "q_perp_star", "q_H_star", "q_m", "tau_perp",
                            "tau_H", "tau_tr"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_NEAR(j["gamma0"].get<double>(), 0.0475, 1e-12);
    EXPECT_TRUE(fs::exists(dir / "d" / "dispersion.csv"));
    const auto bad = run("dispersion --dim 2 --phi 0.25 --alpha 1.0", dir);
    EXPECT_EQ(bad.code, 2);
    EXPECT_NE(bad.err.find("--alpha"), std::string::npos) << bad.err;
    const auto bad_model = run("dispersion --dim 2 --phi 0.25 --alpha 0.9 --transport nope", dir);
    EXPECT_EQ(bad_model.code, 2);
    EXPECT_NE(bad_model.err.find("nope"), std::string::npos) << bad_model.err;
}

// The particles' viscosity measurement: Enskog's nu at the same state point, the measured
// factor of the continuum's table, a ratio of order one at phi = 0.3 (a quick, noisy run).
TEST(CliCommands, ViscosityMeasuresTheParticlesAgainstEnskog) {
    const auto dir = scratch("viscosity");
    const std::string cmd = std::string(GRANFLOW_EXE) +
                            " viscosity --phi 0.3,0.6 --runs 2 --n 400 --melt 40 --json > " +
                            (dir / "out.json").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream in(dir / "out.json");
    const auto j = nlohmann::json::parse(in);
    ASSERT_EQ(j["points"].size(), 2u);
    const auto& p = j["points"][0];
    const double n = 0.3 / (std::numbers::pi / 4);
    const granflow::physics::GasModel enskog{2, 1.0,
                                             granflow::physics::TransportModel::elastic_enskog};
    EXPECT_NEAR(p["nu_enskog"].get<double>(), enskog.transport(n, 1.0).eta / n, 1e-12);
    EXPECT_NEAR(p["k_sigma"].get<double>(), 2 * std::numbers::pi / std::sqrt(400 / n), 1e-12);
    EXPECT_GT(p["ratio"].get<double>(), 0.3); // two runs of 400 disks: within a factor of 3
    EXPECT_LT(p["ratio"].get<double>(), 3.0);
    EXPECT_EQ(j["points"][1]["measured_factor"].get<double>(), 1.09);
}

// The particles' HCS noise measurement: the box's k from the linear theory's k_perp*, the
// theory's stationary S_perp beside the measured one, Garzo-Dufty's cooling rate, and the
// granular spectra of dispersion scaled by the continuum's table.
TEST(CliCommands, NoiseMeasuresTheParticlesTransverseNoise) {
    const auto dir = scratch("noise");
    const std::string cmd = std::string(GRANFLOW_EXE) +
                            " noise --alpha 0.9 --phi 0.245 --runs 2 --length 1000 --relax 50 "
                            "--json > " +
                            (dir / "out.json").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream in(dir / "out.json");
    const auto j = nlohmann::json::parse(in);
    ASSERT_EQ(j["points"].size(), 1u);
    const auto& p = j["points"][0];
    EXPECT_NEAR(p["k_over_kperp"].get<double>(), 1.6, 0.05); // N rounded to whole disks
    const double kk = p["k_over_kperp"].get<double>();
    EXPECT_NEAR(p["s_perp_theory"].get<double>(), kk * kk / (kk * kk - 1), 1e-3);
    EXPECT_NEAR(p["zeta"].get<double>(), p["zeta_theory"].get<double>(),
                0.03 * p["zeta_theory"].get<double>());
    EXPECT_GT(p["ratio"].get<double>(), 0.7); // two short runs: within 30 %
    EXPECT_LT(p["ratio"].get<double>(), 1.3);
    const auto theory = [&](const std::string& noise) {
        const std::string c = std::string(GRANFLOW_EXE) +
                              " dispersion --dim 2 --phi 0.05 --alpha 0.9 --L 400 --spectra-tau "
                              "1e4 --shells 40 --no-plot --json --noise " +
                              noise + " --out " + (dir / "d").string() + " > " +
                              (dir / "d.json").string();
        EXPECT_EQ(std::system(c.c_str()), 0);
        std::ifstream f(dir / "d.json");
        return nlohmann::json::parse(f)["noisy_spectra"];
    };
    const auto ll = theory("landau_lifshitz"), granular = theory("granular");
    const double r = granflow::physics::measured_stress_noise_ratio(0.9, 0.05);
    EXPECT_EQ(granular["stress_noise"].get<double>(), r);
    const double k = granular["k"][39].get<double>(); // a stable shell: stationary after 1e4
    ASSERT_GT(ll["perp"][39].get<double>(), 1.0) << k;
    EXPECT_NEAR(granular["perp"][39].get<double>() / ll["perp"][39].get<double>(), r, 1e-9);
}

namespace {
// A small coupled scene: 2000 disks, the continuum on 16^2 cells from tau = 3 to 8.
const std::string kCoupledScene = R"([run]
kind = "coupled"
tau_end = 8.0
[system]
dimension = 2
N = 2000
L = 80.0
epsilon = 0.1
[particles]
equilibration = 2.0
[coupling]
tau_0 = 3.0
[continuum]
grid = 16
[observables]
series_dtau = 1.0
fields_tau = [8.0]
)";
} // namespace

// A coupled scene end to end: particles to tau_end, the continuum from their fields at tau_0,
// the comparison; the hand-over conserves the energy, and bad coupling keys are refused.
TEST(CliCommands, CoupledSceneRunsBothAndCompares) {
    const auto dir = scratch("coupled_scene");
    const std::string text = kCoupledScene;
    const auto scene = write_scene(dir, text);
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* p : {"particles/particles.h5", "continuum/continuum.h5", "compare/report.md",
                          "compare/frames.csv", "summary.json"})
        EXPECT_TRUE(fs::exists(dir / "out" / p)) << p;
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["kind"], "coupled");
    EXPECT_NEAR(s["continuum"]["tau"].get<double>(), 8.0, 1e-9);
    EXPECT_NEAR(s["particles"]["tau"].get<double>(), 8.0, 0.01);
    // Both wrote the hand-over frame and the last; at tau_0 the energies agree exactly.
    std::ifstream in(dir / "out" / "compare" / "frames.csv");
    std::string header, first, second;
    std::getline(in, header);
    std::getline(in, first);
    std::getline(in, second);
    double tau, ep, ec;
    ASSERT_EQ(std::sscanf(first.c_str(), "%lf,%lf,%lf", &tau, &ep, &ec), 3) << first;
    EXPECT_NEAR(tau, 3.0, 1e-12);
    EXPECT_NEAR(ec / ep, 1.0, 1e-10);
    ASSERT_EQ(std::sscanf(second.c_str(), "%lf,%lf,%lf", &tau, &ep, &ec), 3) << second;
    EXPECT_NEAR(tau, 8.0, 1e-12);
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set continuum.initial.kind=\"noise\"",
                   dir, "continuum.initial.kind");
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set observables.fields_grid=32",
                   dir, "observables.fields_grid");
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set coupling.tau_0=9",
                   dir, "coupling.tau_0");
}

// A fluctuating continuum from the particles' raw fields: its fixed steps land each frame up to
// a step past its tau, and the comparison still pairs every frame with the particles' (before,
// only the hand-over frame was compared). 2000 disks on 8^2 cells: 31 per cell.
TEST(CliCommands, CoupledFluctuatingContinuumComparesEveryFrame) {
    const auto dir = scratch("coupled_fluct");
    std::string text = kCoupledScene;
    text.replace(text.find("grid = 16"), 9, "grid = 8\nfluctuating = true\nfixed_step = 0.05");
    text.replace(text.find("tau_0 = 3.0"), 11, "tau_0 = 3.0\nsmoothing = 0.0");
    text.replace(text.find("fields_tau = [8.0]"), 18, "fields_tau = [5.0, 8.0]");
    const auto scene = write_scene(dir, text);
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream in(dir / "out" / "compare" / "frames.csv");
    std::string line;
    std::getline(in, line); // header
    std::vector<double> taus;
    while (std::getline(in, line)) {
        double tau;
        if (std::sscanf(line.c_str(), "%lf", &tau) == 1) taus.push_back(tau);
    }
    ASSERT_EQ(taus.size(), 3u);
    EXPECT_NEAR(taus[0], 3.0, 1e-12);
    EXPECT_GE(taus[1], 5.0);
    EXPECT_LT(taus[1], 5.2); // one step of 0.05 tau_H at most past it
    EXPECT_GE(taus[2], 8.0);
}

namespace {
// A small coupled scene (N = 4000, L = 120, epsilon = 0.1, hand-over at tau = 2, to tau = 4) on
// the given continuum grid.
std::string small_coupled(int grid) {
    return R"([run]
kind = "coupled"
tau_end = 4.0
[system]
dimension = 2
N = 4000
L = 120.0
epsilon = 0.1
[particles]
equilibration = 2.0
[coupling]
tau_0 = 2.0
[continuum]
grid = )" + std::to_string(grid) +
           R"(
[observables]
series_dtau = 1.0
fields_tau = [4.0]
)";
}
} // namespace

// The hand-over's smoothing, per shell (continuum.h5 initial_smoothing): by default every shell
// is smoothed by exp(-k^2 s^2/2); with coupling.keep_unstable the shells below the larger of
// the linear theory's thresholds are handed over whole and those above lose less. The hand-over
// energy is matched either way, and keep_unstable is refused where nothing is smoothed.
TEST(CliCommands, HandOverKeepsTheUnstableShellsWhenAsked) {
    const auto dir = scratch("keep_unstable");
    const std::string text = small_coupled(32);
    const auto scene = write_scene(dir, text);
    struct Kept {
        std::vector<double> k, flow, density;
        double k_c;
    };
    auto kept = [&](const std::string& name, const std::string& extra) {
        const auto r =
            run("run " + scene.string() + " --out " + (dir / name).string() + extra, dir);
        EXPECT_EQ(r.code, 0) << r.err;
        auto f = granflow::h5::File::open((dir / name / "continuum" / "continuum.h5").string());
        auto g = f.root().group("initial_smoothing");
        return Kept{g.read_doubles("k"), g.read_doubles("flow_kept"),
                    g.read_doubles("density_kept"), g.attribute_double("k_c")};
    };
    const auto all = kept("all", "");
    const auto unstable = kept("unstable", " --set coupling.keep_unstable=true");
    const double s = 120.0 / 32; // the default smoothing: one cell
    EXPECT_EQ(all.k_c, 0.0);
    const granflow::LinearTheory lt(
        granflow::physics::GasModel{2, 0.9, granflow::physics::TransportModel::elastic_enskog},
        granflow::physics::volume_fraction(2, 4000 / (120.0 * 120.0)));
    const double kc =
        std::max(lt.q_perp_star(), lt.q_heat_star().value_or(0.0)) * std::sqrt(lt.gamma0());
    EXPECT_NEAR(unstable.k_c, kc, 1e-12 * kc);
    ASSERT_EQ(all.k.size(), 16u);
    int below = 0;
    for (std::size_t m = 0; m < all.k.size(); ++m) {
        const double k = all.k[m];
        EXPECT_NEAR(k, 2 * std::numbers::pi * (m + 1) / 120.0, 1e-12);
        // A shell holds modes with |k| within half a shell of its own: the factor spans them.
        const double lo = std::exp(-std::pow((m + 1.5) * 2 * std::numbers::pi / 120.0 * s, 2)),
                     hi = std::exp(-std::pow((m + 0.5) * 2 * std::numbers::pi / 120.0 * s, 2));
        EXPECT_GE(all.flow[m], lo) << m;
        EXPECT_LE(all.flow[m], hi) << m;
        if ((m + 1.5) * 2 * std::numbers::pi / 120.0 <= kc) {
            ++below;
            EXPECT_DOUBLE_EQ(unstable.flow[m], 1.0) << m;
            EXPECT_DOUBLE_EQ(unstable.density[m], 1.0) << m;
        }
        EXPECT_GE(unstable.flow[m], all.flow[m]) << m;
    }
    EXPECT_GE(below, 3); // k_c = 0.25: shells 1-3 lie wholly below it
    // The per-shell filters: Wiener takes more of every shell than subtraction (its gains are
    // the squares of subtraction's), and the report says what each removed, shell by shell.
    // On 16^2 (15.6 particles per cell): they leave the cells' structure above the noise,
    // which at 3.9 per cell the deterministic continuum does not resolve.
    const std::string coarse = " --set continuum.grid=16 --set coupling.filter=";
    const auto wiener = kept("wiener", coarse + "wiener");
    const auto sub = kept("subtraction", coarse + "subtraction");
    ASSERT_EQ(sub.k.size(), 8u);
    for (std::size_t m = 0; m < sub.k.size(); ++m) EXPECT_LE(wiener.flow[m], sub.flow[m]) << m;
    {
        std::ifstream in(dir / "subtraction" / "compare" / "report.md");
        std::stringstream ss;
        ss << in.rdbuf();
        const std::string report = ss.str();
        const auto at = report.find("## What the hand-over removed");
        ASSERT_NE(at, std::string::npos);
        EXPECT_NE(report.find("(subtraction)", at), std::string::npos);
        EXPECT_NE(report.find("| 8 | ", at), std::string::npos); // one row per shell
        EXPECT_EQ(summary(dir / "subtraction")["filter"], "subtraction");
    }
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set coupling.keep_unstable=1.5",
                   dir, "coupling.keep_unstable");
}

// coupling.fluctuating_until: the continuum runs fluctuating from the particles' raw fields to
// the switch, then deterministic from its frame there, filtered (Wiener by default); one
// comparison covers both phases, and the chain's keys are checked before anything runs.
TEST(CliCommands, CoupledRunSwitchesFromFluctuatingToDeterministic) {
    const auto dir = scratch("coupled_switch");
    auto text = small_coupled(16);
    text.replace(text.find("tau_0 = 2.0"), 11, "tau_0 = 2.0\nfluctuating_until = 3.0");
    text.replace(text.find("series_dtau = 1.0"), 17, "series_dtau = 0.5");
    const auto scene = write_scene(dir, text);
    const auto out = dir / "out";
    const auto r = run("run " + scene.string() + " --out " + out.string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(out);
    EXPECT_EQ(s["filter"], "wiener");
    EXPECT_DOUBLE_EQ(s["fluctuating_until"].get<double>(), 3.0);
    EXPECT_EQ(s["continuum_fluctuating"]["status"], "tau_end reached");
    EXPECT_EQ(s["continuum"]["status"], "tau_end reached");
    EXPECT_EQ(s["continuum"]["handover"]["filter"], "wiener");
    // One comparison of both phases: the hand-over frame (fluctuating) and tau_end.
    EXPECT_FALSE(fs::exists(out / "compare_fluctuating"));
    {
        std::ifstream in(out / "compare" / "frames.csv");
        std::string line;
        std::getline(in, line);
        std::vector<double> taus;
        while (std::getline(in, line)) taus.push_back(std::stod(line));
        ASSERT_GE(taus.size(), 3u); // the hand-over, the switch and tau_end
        EXPECT_NEAR(taus.front(), 2.0, 0.01);
        EXPECT_NEAR(taus.back(), 4.0, 0.01);
    }
    // The fluctuating phase wrote the hand-over and the switch; the deterministic one starts
    // at the switch (within the fluctuating phase's last step) and ends at tau_end.
    auto taus = [](const fs::path& file) {
        auto f = granflow::h5::File::open(file.string());
        return f.root().group("fields").read_doubles("tau");
    };
    const auto fl = taus(out / "continuum_fluctuating" / "continuum.h5");
    ASSERT_EQ(fl.size(), 2u);
    EXPECT_NEAR(fl[0], 2.0, 0.01);
    EXPECT_GE(fl[1], 3.0);
    EXPECT_LT(fl[1], 3.1);
    const auto det = taus(out / "continuum" / "continuum.h5");
    ASSERT_FALSE(det.empty());
    EXPECT_NEAR(det.back(), 4.0, 1e-6);
    const std::string base = "run " + scene.string() + " --out " + (dir / "bad").string();
    expect_refused(base + " --set coupling.fluctuating_until=2", dir, "coupling.fluctuating_until");
    expect_refused(base + " --set coupling.fluctuating_until=5", dir, "coupling.fluctuating_until");
    expect_refused(base + " --set continuum.fluctuating=true --set continuum.fixed_step=0.025", dir,
                   "continuum.fluctuating");
    expect_refused(base + " --set coupling.fluctuating_step=0", dir, "coupling.fluctuating_step");
    expect_refused(base + " --set coupling.fluctuating_noise=\"brey\"", dir,
                   "coupling.fluctuating_noise");
    expect_refused(base + " --set coupling.fluctuating_noise=\"granular\" --set system.epsilon=0.5",
                   dir, "coupling.fluctuating_noise");
    EXPECT_FALSE(fs::exists(dir / "bad"));
    // The fluctuating phase's noise: the particles' measured one, recorded in its dynamics.
    const auto granular = dir / "granular";
    ASSERT_EQ(run("run " + scene.string() + " --out " + granular.string() +
                      " --set coupling.fluctuating_noise=\"granular\"",
                  dir)
                  .code,
              0);
    EXPECT_EQ(summary(granular)["fluctuating_noise"], "granular");
    auto f =
        granflow::h5::File::open((granular / "continuum_fluctuating" / "continuum.h5").string());
    const auto dynamics = nlohmann::json::parse(
        f.root().group("restart").group("frame_0").attribute_string("dynamics"));
    EXPECT_EQ(dynamics["continuum.noise"], "granular");
}

// The per-shell filters' noise model is the particles' own sampling noise: in an elastic gas
// (no flow but the cell means' noise) the velocity power the continuum is handed equals the
// expected noise, d <1/(2 N_c)>/(1 - kappa) per cell, on the particles' grid (3.9 per cell) and
// block-averaged onto a coarser one (15.6). Measured: 0.96-1.01 over seeds; the sampling error
// of the total is 1-2 %.
TEST(CliCommands, HandOverNoiseIsTheParticlesSamplingNoise) {
    const auto dir = scratch("handover_noise");
    const auto particles = write_scene(dir, R"([run]
kind = "particles"
tau_end = 2.0
[system]
dimension = 2
N = 16000
L = 240.0
epsilon = 0.0
seed = 4
[particles]
equilibration = 2.0
[observables]
series_dtau = 1.0
fields_grid = 64
fields_tau = [2.0]
)");
    ASSERT_EQ(run("run " + particles.string() + " --out " + (dir / "p").string(), dir).code, 0);
    std::ofstream(dir / "c.toml") << R"([run]
kind = "continuum"
tau_end = 2.05
[system]
dimension = 2
N = 16000
L = 240.0
epsilon = 0.0
[continuum]
grid = 64
[continuum.initial]
kind = "file"
path = ")" << (dir / "p" / "particles.h5").string()
                                  << R"("
filter = "subtraction"
[observables]
series_dtau = 1.0
)";
    for (const int grid : {64, 32}) {
        const auto out = dir / ("c" + std::to_string(grid));
        const auto r = run("run " + (dir / "c.toml").string() + " --out " + out.string() +
                               " --set continuum.grid=" + std::to_string(grid),
                           dir);
        ASSERT_EQ(r.code, 0) << r.err;
        const auto h = summary(out)["handover"];
        EXPECT_EQ(h["filter"], "subtraction");
        const double ratio = h["flow_energy"].get<double>() / h["flow_noise"].get<double>();
        EXPECT_NEAR(ratio, 1.0, 0.05) << grid;
        // Subtraction takes at most the noise from each shell (cell averages: a flat shape).
        auto f = granflow::h5::File::open((out / "continuum.h5").string());
        auto g = f.root().group("initial_smoothing");
        const auto removed = g.read_doubles("flow_energy_removed");
        const auto noise = g.read_doubles("flow_noise");
        ASSERT_EQ(removed.size(), static_cast<std::size_t>(grid / 2));
        for (std::size_t m = 0; m < removed.size(); ++m)
            EXPECT_LE(removed[m], noise[m] * (1 + 1e-12)) << grid << " shell " << m + 1;
    }
}

// compare and analyze take the continuum's gas model from the file's stored settings (not by
// re-parsing its scene text): a coupled run with the dilute model and Torquato's contact value
// is compared with that model, its report says so, and a continuum file whose stored settings
// are gone or name a model granflow does not know is refused with the file's name.
TEST(CliCommands, CompareUsesTheContinuumsStoredGasModel) {
    const auto dir = scratch("compare_model");
    const auto scene = write_scene(dir, R"([run]
kind = "coupled"
tau_end = 5.0
[system]
dimension = 2
N = 2000
L = 80.0
epsilon = 0.1
[particles]
equilibration = 2.0
[coupling]
tau_0 = 3.0
[continuum]
grid = 16
transport = "dilute"
contact_value = "torquato"
[observables]
fields_tau = [5.0]
)");
    const auto out = dir / "out";
    const auto r = run("run " + scene.string() + " --out " + out.string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto c =
        granflow::analysis::open_field_file((out / "continuum" / "continuum.h5").string());
    EXPECT_EQ(c.model.model, granflow::physics::TransportModel::dilute);
    EXPECT_TRUE(c.model.close_packing);
    EXPECT_EQ(c.model.d, 2);
    const auto p =
        granflow::analysis::open_field_file((out / "particles" / "particles.h5").string());
    EXPECT_EQ(p.model.model, granflow::physics::TransportModel::elastic_enskog);
    EXPECT_FALSE(p.model.close_packing);
    std::ifstream report(out / "compare" / "report.md");
    std::stringstream ss;
    ss << report.rdbuf();
    EXPECT_NE(ss.str().find("transport dilute"), std::string::npos) << ss.str();
    // The dilute model's collision clock has chi = 1: the frame analysis' clock ratio of a
    // uniform frame is 1 with either model, but its mean-field rate is the model's.
    granflow::analysis::GridFields f;
    f.d = 2;
    f.M = 4;
    f.L = 10.0;
    f.n.assign(16, 0.3);
    f.g.assign(32, 0.0);
    f.energy.assign(16, 0.3);
    granflow::analysis::AnalysisOptions o;
    o.model = c.model;
    EXPECT_NEAR(granflow::analysis::analyse_frame(f, o).clock_ratio, 1.0, 1e-12);
    o.model.d = 3;
    EXPECT_THROW(granflow::analysis::analyse_frame(f, o), std::invalid_argument);
    // Stored settings removed, or naming an unknown model: refused, naming the file.
    for (const std::string edit :
         {"del f['restart/frame_0'].attrs['dynamics']",
          "f['restart/frame_0'].attrs['dynamics'] = numpy.bytes_('{\\\"continuum.transport\\\": "
          "\\\"magic\\\"}')"}) {
        const auto copy = dir / "edited.h5";
        fs::copy_file(out / "continuum" / "continuum.h5", copy,
                      fs::copy_options::overwrite_existing);
        const std::string py = "/usr/bin/python3 -c \"import h5py, numpy; f = h5py.File('" +
                               copy.string() + "', 'r+'); " + edit + "; f.close()\"";
        ASSERT_EQ(std::system(py.c_str()), 0) << py;
        const auto refused =
            run("compare " + (out / "particles" / "particles.h5").string() + " " + copy.string() +
                    " --out " + (dir / "cmp").string() + " --no-plot",
                dir);
        EXPECT_EQ(refused.code, 2) << edit;
        EXPECT_NE(refused.err.find("edited.h5"), std::string::npos) << refused.err;
        EXPECT_EQ(lines(refused.err), 1u) << refused.err;
    }
}

// run.realisations: members with consecutive seeds as separate processes, then the ensemble
// average with standard errors.
TEST(CliCommands, EnsembleRunsMembersWithTheirOwnSeedsAndAverages) {
    const auto dir = scratch("ensemble");
    const auto scene = write_scene(dir, R"([run]
tau_end = 10.0
realisations = 3
parallel = 2
[system]
dimension = 2
N = 1000
L = 60.0
epsilon = 0.1
seed = 7
[particles]
equilibration = 1.0
[observables]
fields_tau = [0.0, 10.0]
fields_grid = 16
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    std::vector<double> energies;
    for (const char* m : {"r000", "r001", "r002"}) {
        const auto s = summary(dir / "out" / m);
        energies.push_back(s["energy_ratio"].get<double>());
        auto f = granflow::h5::File::open((dir / "out" / m / "particles.h5").string());
        EXPECT_NE(f.root().group("parameters").read_string("scene_effective").find("seed = "),
                  std::string::npos);
    }
    EXPECT_NE(energies[0], energies[1]); // different seeds, different histories
    EXPECT_NE(energies[1], energies[2]);
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["realisations"], 3);
    const auto& last = s["particles"].back();
    EXPECT_EQ(last["members"], 3);
    const double mean = (energies[0] + energies[1] + energies[2]) / 3;
    EXPECT_NEAR(last["energy_ratio"].get<double>(), mean, 1e-6 * mean);
    EXPECT_GT(last["energy_ratio_err"].get<double>(), 0.0);
    EXPECT_TRUE(fs::exists(dir / "out" / "ensemble_particles_spectra.csv"));
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set run.realisations=0",
                   dir, "run.realisations");
}

// The ensemble-averaged S_perp(k, tau) of linearised continuum runs started from equilibrium
// noise follows the linear theory: each transverse mode grows as exp(z_perp(k) tau), so the
// shell mean is S_perp(k, 0) times the mean of exp(2 z_perp tau) over the shell's modes
// (white initial noise weights them equally), within four standard errors of the ensemble.
TEST(CliCommands, EnsembleTransverseSpectrumFollowsTheLinearTheory) {
    const auto dir = scratch("ensemble_sperp");
    const double L = 100.0, phi = 0.25, alpha = 0.9, tau = 20.0;
    const int M = 32;
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 20.0
realisations = 8
[system]
dimension = 2
L = 100.0
phi = 0.25
alpha = 0.9
seed = 11
[continuum]
grid = 32
equations = "linearised"
rtol = 1e-8
[continuum.initial]
kind = "noise"
amplitude = 0.1
[observables]
fields_tau = [0.0, 20.0]
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto rows = ensemble_spectra(dir / "out" / "ensemble_continuum_spectra.csv");
    ASSERT_EQ(rows.size(), 2u);
    const granflow::LinearTheory lt(
        granflow::physics::GasModel{2, alpha, granflow::physics::TransportModel::elastic_enskog},
        phi);
    const double k1 = 2 * std::numbers::pi / L;
    int checked = 0;
    for (std::size_t m = 1; m <= static_cast<std::size_t>(M / 4); ++m) {
        double growth = 0, modes = 0;
        for (int kx = -M / 2 + 1; kx < M / 2; ++kx)
            for (int ky = -M / 2 + 1; ky < M / 2; ++ky) {
                const double kk = std::hypot(kx, ky);
                if (std::lround(kk) != static_cast<long>(m)) continue;
                growth += std::exp(2 * lt.shear_rate(kk * k1) * tau);
                modes += 1;
            }
        const auto& s0 = rows.at(0)[m - 1];
        const auto& s1 = rows.at(20)[m - 1];
        const double predicted = s0[1] * growth / modes;
        const double sigma = std::hypot(s1[2], s0[2] * growth / modes);
        EXPECT_LT(std::abs(s1[1] - predicted), 4 * sigma)
            << "m = " << m << ": " << s1[1] << " vs " << predicted << " +- " << sigma;
        ++checked;
    }
    EXPECT_EQ(checked, M / 4);
}

// granflow tradeoff: one run per setting, cost and error against the finest one, the Pareto
// front; the reference's own error is zero and a coarser grid's is not; the cell size at which
// each statistic has converged.
TEST(CliCommands, TradeoffMeasuresCostAndErrorPerSetting) {
    const auto dir = scratch("tradeoff");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 20.0
[system]
dimension = 2
L = 120.0
phi = 0.25
epsilon = 0.1
seed = 5
[continuum]
grid = 32
[continuum.initial]
kind = "noise"
smoothing = 6.0
[observables]
fields_tau = [0.0, 10.0, 20.0]
)");
    const auto r = run("tradeoff " + scene.string() + " --out " + (dir / "out").string() +
                           " --grids 16,32 --rtols 1e-5 --no-plot",
                       dir);
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream in(dir / "out" / "tradeoff.csv");
    std::string header, coarse, fine;
    std::getline(in, header);
    std::getline(in, coarse);
    std::getline(in, fine);
    auto field = [](const std::string& line, int k) {
        std::stringstream ss(line.substr(line.find("\",") + 2));
        std::string tok;
        for (int i = 0; i <= k; ++i) std::getline(ss, tok, ',');
        return std::stod(tok);
    };
    EXPECT_GT(field(coarse, 0), 0.0); // wall seconds
    EXPECT_GT(field(coarse, 1), 1.0); // peak MB
    EXPECT_GT(field(coarse, 3), 0.0); // error of E against the 32^2 run
    EXPECT_LT(field(coarse, 3), 0.5);
    EXPECT_EQ(field(fine, 3), 0.0); // the reference itself
    // Steps per collision time from each run's integrator series: the finer grid's explicit
    // limits are tighter, so it takes more.
    EXPECT_GT(field(coarse, 8), 0.0);
    EXPECT_GT(field(fine, 8), field(coarse, 8));
    EXPECT_GT(field(coarse, 9), field(coarse, 8)); // several right-hand sides per step
    // Convergence per statistic: E of the 16^2 run (7.5 sigma cells) lies within the default
    // tolerance (0.1) of the 32^2 reference, so E has converged at cells up to 7.5 sigma and
    // enters the Pareto front; with a tolerance below its error it has not.
    ASSERT_LT(field(coarse, 3), 0.1);
    std::ifstream md(dir / "out" / "tradeoff.md");
    const std::string table((std::istreambuf_iterator<char>(md)), {});
    EXPECT_NE(table.find("E at cells up to 7.5;"), std::string::npos) << table;
    const double tight = 0.5 * field(coarse, 3);
    const auto r2 =
        run("tradeoff " + scene.string() + " --out " + (dir / "tight").string() +
                " --grids 16,32 --rtols 1e-5 --no-plot --tolerance " + std::to_string(tight),
            dir);
    ASSERT_EQ(r2.code, 0) << r2.err;
    std::ifstream md2(dir / "tight" / "tradeoff.md");
    const std::string table2((std::istreambuf_iterator<char>(md2)), {});
    EXPECT_NE(table2.find("E not on these grids;"), std::string::npos) << table2;
}

// Command arguments that produced nan or ran on garbage before: exit 2, one line naming the
// argument.
TEST(CliCommands, ArgumentsThatMeanNothingAreRefused) {
    const auto dir = scratch("bad_arguments");
    const auto scene = write_scene(dir, R"([run]
kind = "continuum"
tau_end = 1.0
[system]
dimension = 2
L = 60.0
phi = 0.25
epsilon = 0.1
[continuum]
grid = 16
[continuum.initial]
smoothing = 8.0
[observables]
fields_tau = [1.0]
)");
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "c").string(), dir).code, 0);
    const std::string file = (dir / "c" / "continuum.h5").string();
    for (const auto& [args, key] : std::vector<std::pair<std::string, std::string>>{
             {"dispersion --dim 3 --phi 0.85 --alpha 0.9", "--phi"},
             {"dispersion --dim 2 --phi 1e-300 --alpha 0.9", "--phi"},
             {"dispersion --dim 2 --phi 0.2 --alpha 0.9 --L inf", "--L"},
             {"dispersion --dim 2 --phi 0.2 --alpha 0.9 --L 1e300", "--L"},
             {"dispersion --dim 2 --phi 0.2 --alpha 0.9 --L 1e-300", "--L"},
             {"viscosity --phi 0.9", "--phi"},
             {"viscosity --phi 0.3 --runs 1", "--runs"},
             {"viscosity --phi 0.3 --amplitude nan", "--amplitude"},
             {"viscosity --phi 0.3 --n 10", "--n"},
             {"noise --alpha 0.3 --phi 0.2", "--alpha"},
             {"noise --alpha 0.9 --phi 0.6", "--phi"},
             {"noise --alpha 1 --phi 0.2", "--n"},
             {"noise --alpha 0.9 --phi 0.2 --k-over-kperp 0.9", "--k-over-kperp"},
             {"dispersion --dim 2 --phi 0.2 --alpha 0.9 --L 100 --spectra-tau 1 --noise x",
              "--noise"},
             {"dispersion --dim 2 --phi 0.2 --alpha 0.3 --L 100 --spectra-tau 1 --noise granular",
              "--noise"},
             {"analyze " + file + " --bin nan", "--bin"},
             {"analyze " + file + " --bin 0", "--bin"},
             {"analyze " + file + " --tau nan", "--tau"}}) {
        const auto r = run(args, dir);
        EXPECT_EQ(r.code, 2) << args << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1u) << r.err;
        EXPECT_NE(r.err.find(key), std::string::npos) << r.err;
    }
}

// Field files with datasets of the wrong shape (crafted, or from another program) were read
// past their ends: every reader refuses them, exit 2, one line naming the file.
TEST(CliCommands, FieldFilesOfTheWrongShapeAreRefused) {
    const auto dir = scratch("bad_shapes");
    const auto scene = write_scene(dir, R"([run]
kind = "coupled"
tau_end = 3.0
[system]
dimension = 2
N = 2000
L = 80.0
epsilon = 0.1
[particles]
equilibration = 1.0
[coupling]
tau_0 = 1.0
[continuum]
grid = 16
[observables]
fields_tau = [2.0, 3.0]
)");
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "out").string(), dir).code, 0);
    const auto particles = dir / "out" / "particles" / "particles.h5";
    const auto continuum = dir / "out" / "continuum" / "continuum.h5";
    const std::vector<std::pair<fs::path, std::string>> edits = {
        {continuum, "v = f['fields/ux/value'][:-1]; del f['fields/ux/value']; "
                    "f['fields/ux/value'] = v"},
        {continuum, "v = f['fields/theta/value'][:-1]; del f['fields/theta/value']; "
                    "f['fields/theta/value'] = v"},
        {continuum, "v = f['fields/n/value'][:, :8, :]; del f['fields/n/value']; "
                    "f['fields/n/value'] = v"},
        {continuum, "del f['fields/ln_energy_ratio']; f['fields/ln_energy_ratio'] = "
                    "numpy.zeros(0)"},
        {particles, "v = f['fields/g/value'][:-1]; del f['fields/g/value']; "
                    "f['fields/g/value'] = v"},
        {particles, "v = f['fields/T/value'][:-1]; del f['fields/T/value']; "
                    "f['fields/T/value'] = v"}};
    int k = 0;
    for (const auto& [source, edit] : edits) {
        const auto copy = dir / ("edited_" + std::to_string(k++) + ".h5");
        fs::copy_file(source, copy, fs::copy_options::overwrite_existing);
        const std::string py = "/usr/bin/python3 -c \"import h5py, numpy; f = h5py.File('" +
                               copy.string() + "', 'r+'); " + edit + "; f.close()\"";
        ASSERT_EQ(std::system(py.c_str()), 0) << py;
        const auto r = run("analyze " + copy.string() + " --out " + (dir / "a").string(), dir);
        EXPECT_EQ(r.code, 2) << edit << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1u) << r.err;
        EXPECT_NE(r.err.find(copy.filename().string()), std::string::npos) << r.err;
    }
}
