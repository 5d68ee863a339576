// The granflow program end to end: exit codes, one-line errors, no partial outputs, and scene
// keys that arrive where they are used.

#include "granflow/io/hdf5.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/physics/gas_model.hpp"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

namespace fs = std::filesystem;

namespace {

struct Result {
    int code;
    std::string err;
};

fs::path scratch(const std::string& name) {
    const fs::path p = fs::temp_directory_path() / ("granflow_cli_" + name);
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
}

Result run(const std::string& args, const fs::path& dir) {
    const auto err = dir / "stderr.txt";
    const std::string cmd =
        std::string(GRANFLOW_EXE) + " " + args + " --quiet 2> " + err.string() + " > /dev/null";
    const int status = std::system(cmd.c_str());
    std::ifstream in(err);
    std::stringstream ss;
    ss << in.rdbuf();
    return {WEXITSTATUS(status), ss.str()};
}

// Runs granflow and returns what it printed on stdout (for --json).
std::string run_stdout(const std::string& args, const fs::path& dir) {
    const auto out = dir / "stdout.txt";
    const std::string cmd = std::string(GRANFLOW_EXE) + " " + args + " > " + out.string();
    if (std::system(cmd.c_str()) != 0) return "";
    std::ifstream in(out);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// A run with bad input exits 2 and its one-line error names `key`.
void expect_refused(const std::string& args, const fs::path& dir, const std::string& key) {
    const auto r = run(args, dir);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_NE(r.err.find(key), std::string::npos) << r.err;
}

// Ensemble spectra of a run: tau -> rows of (k, S_perp, err, S_nn, err); `file` is
// ensemble_continuum_spectra.csv.
std::map<long, std::vector<std::array<double, 5>>> ensemble_spectra(const fs::path& file) {
    std::ifstream in(file);
    std::string line;
    std::getline(in, line);
    std::map<long, std::vector<std::array<double, 5>>> rows;
    while (std::getline(in, line)) {
        double t, k, S, e, a, b;
        if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &t, &k, &S, &e, &a, &b) == 6)
            rows[std::lround(t)].push_back({k, S, e, a, b});
    }
    return rows;
}

fs::path write_scene(const fs::path& dir, const std::string& text) {
    const auto p = dir / "scene.toml";
    std::ofstream(p) << text;
    return p;
}

const char* kTiny = R"([run]
kind = "particles"
tau_end = 4.0

[system]
dimension = 2
N = 300
phi = 0.2
epsilon = 0.2
seed = 3

[particles]
equilibration = 2.0
)";

nlohmann::json summary(const fs::path& out) {
    std::ifstream in(out / "summary.json");
    return nlohmann::json::parse(in);
}

// No temporary output is left behind in an output directory.
void expect_no_temporaries(const fs::path& out) {
    for (const auto& e : fs::directory_iterator(out))
        EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

std::size_t lines(const std::string& s) {
    std::size_t n = 0;
    for (char c : s) n += c == '\n';
    return n;
}

} // namespace

TEST(Cli, TinySceneWritesSummaryAndH5md) {
    const auto dir = scratch("tiny");
    const auto scene = write_scene(dir, kTiny);
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "out");
    for (const char* key : {"tau", "t", "collisions", "energy_ratio", "tc_collisions", "overlaps",
                            "wall_seconds", "collisions_per_second"})
        EXPECT_TRUE(s.contains(key)) << key;
    EXPECT_NEAR(s["tau"].get<double>(), 4.0, 1e-9);
    EXPECT_EQ(s["collisions"].get<long>(), 600);
    EXPECT_EQ(s["overlaps"].get<long>(), 0);
    EXPECT_LT(s["energy_ratio"].get<double>(), 1.0);
    auto f = granflow::h5::File::open((dir / "out" / "particles.h5").string());
    auto root = f.root();
    EXPECT_TRUE(root.exists("h5md"));
    EXPECT_NE(root.group("parameters").read_string("scene").find("epsilon = 0.2"),
              std::string::npos);
    expect_no_temporaries(dir / "out");
}

TEST(Cli, MisspeltKeyFailsWithOneLineNamingFileLineAndKey) {
    const auto dir = scratch("misspelt");
    std::string text = kTiny;
    text.replace(text.find("equilibration"), 13, "equilibraton");
    const auto scene = write_scene(dir, text);
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(scene.string() + ":13: particles.equilibraton = 2.0"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir / "out" / "particles.h5"));
}

TEST(Cli, BadValuesExitTwoAndLeaveEarlierOutputsIntact) {
    const auto dir = scratch("bad");
    const auto scene = write_scene(dir, kTiny);
    const auto out = dir / "out";
    fs::create_directories(out);
    std::ofstream(out / "summary.json") << "earlier";
    struct Case {
        std::string set, needle;
    };
    for (const Case& c :
         {Case{"system.epsilon=1.5", "system.epsilon = 1.5"}, Case{"system.N=1", "system.N = 1"},
          Case{"run.tau_end=-1", "run.tau_end = -1"}, Case{"system.phi=0.95", "system.phi = 0.95"},
          Case{"particles.tc=-0.1", "particles.tc = -0.1"},
          Case{"system.dimension=4", "system.dimension = 4"},
          Case{"run.kind=fluid", "run.kind = \"fluid\""}}) {
        const auto r =
            run("run " + scene.string() + " --out " + out.string() + " --set " + c.set, dir);
        EXPECT_EQ(r.code, 2) << c.set << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1u) << r.err;
        EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    }
    std::ifstream in(out / "summary.json");
    std::string content;
    in >> content;
    EXPECT_EQ(content, "earlier");
    EXPECT_FALSE(fs::exists(out / "particles.h5"));
    expect_no_temporaries(out);
}

TEST(Cli, UnwritableOutputAndMissingSceneFail) {
    const auto dir = scratch("unwritable");
    const auto scene = write_scene(dir, kTiny);
    auto r = run("run " + scene.string() + " --out /proc/granflow_cannot_be_here", dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("/proc/granflow_cannot_be_here"), std::string::npos) << r.err;
    r = run("run " + (dir / "nope.toml").string(), dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("nope.toml"), std::string::npos) << r.err;
}

TEST(Cli, SameSeedSameOutputDifferentSeedDifferent) {
    const auto dir = scratch("seed");
    const auto scene = write_scene(dir, kTiny);
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "a").string(), dir).code, 0);
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "b").string(), dir).code, 0);
    ASSERT_EQ(
        run("run " + scene.string() + " --out " + (dir / "c").string() + " --set system.seed=4",
            dir)
            .code,
        0);
    const auto a = summary(dir / "a"), b = summary(dir / "b"), c = summary(dir / "c");
    EXPECT_EQ(a["t"], b["t"]);
    EXPECT_EQ(a["energy_ratio"], b["energy_ratio"]);
    EXPECT_NE(a["energy_ratio"], c["energy_ratio"]);
    auto read = [](const fs::path& p) {
        auto f = granflow::h5::File::open((p / "particles.h5").string());
        return f.root().group("observables/energy_ratio").read_doubles("value");
    };
    EXPECT_EQ(read(dir / "a"), read(dir / "b"));
}

TEST(Cli, EveryDocumentedKeyArrivesWhereItIsUsed) {
    const auto dir = scratch("keys");
    const auto scene = write_scene(dir, kTiny);
    const std::string sets =
        " --set system.N=400 --set particles.tc=0.5 --set particles.rescale_factor=1.1"
        " --set particles.cell_width=2.0 --set particles.sort_interval=1.0"
        " --set observables.series_dtau=0.5 --set observables.histogram_tau=[1.0,2.0]"
        " --set observables.histogram_bins=20 --set observables.histogram_range=4.0"
        " --set observables.fields_tau=[3.0] --set observables.fields_grid=8"
        " --set observables.fields_kernel=cic --set observables.snapshot_tau=[0.0,4.0]"
        " --set particles.equilibration=1.0";
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string() + sets, dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["N"].get<long>(), 400);
    EXPECT_GT(s["tc_collisions"].get<long>(), 0); // t_c = 0.5 is long: TC fires often
    EXPECT_GT(s["rescalings"].get<long>(), 0);    // cooled by more than 1.1
    auto f = granflow::h5::File::open((dir / "out" / "particles.h5").string());
    auto root = f.root();
    granflow::h5::Dims dims;
    root.group("observables/tau").read_doubles("value", &dims);
    EXPECT_EQ(dims[0], 9u); // tau = 0, 0.5, ..., 4
    root.group("observables/velocity_distribution/component").read_doubles("value", &dims);
    EXPECT_EQ(dims, (granflow::h5::Dims{2, 20}));
    EXPECT_EQ(root.group("observables/velocity_distribution").attribute_double("range"), 4.0);
    root.group("fields/n").read_doubles("value", &dims);
    EXPECT_EQ(dims, (granflow::h5::Dims{1, 8, 8}));
    EXPECT_EQ(root.group("fields").attribute_string("kernel"), "cic");
    root.group("particles/all/position").read_doubles("value", &dims);
    EXPECT_EQ(dims, (granflow::h5::Dims{2, 400, 2}));
    EXPECT_EQ(root.group("parameters").attribute_double("equilibration"), 1.0);
}

// A collapse stops the run with a clear error; what it wrote up to there stays (series to
// the failure, summary with the reason).
TEST(Cli, InelasticCollapseStopsWithAClearErrorAndKeepsItsOutput) {
    const auto dir = scratch("collapse");
    const auto scene = write_scene(dir, R"([run]
tau_end = 200.0
[system]
dimension = 2
N = 1000
phi = 0.4
alpha = 0.1
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("inelastic collapse at tau ="), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("particles.tc"), std::string::npos) << r.err;
    ASSERT_TRUE(fs::exists(dir / "out" / "particles.h5"));
    const auto failed = summary(dir / "out");
    EXPECT_EQ(failed["stop_reason"].get<std::string>(), "failed");
    EXPECT_NE(failed["error"].get<std::string>().find("inelastic collapse"), std::string::npos);
    EXPECT_LT(failed["tau"].get<double>(), 200.0);
    // The TC model rescues the same scene.
    const auto ok = run("run " + scene.string() + " --out " + (dir / "out").string() +
                            " --set particles.tc=1e-4 --set run.tau_end=40",
                        dir);
    EXPECT_EQ(ok.code, 0) << ok.err;
    EXPECT_GT(summary(dir / "out")["tc_collisions"].get<long>(), 0);
}

// A long cooling run passes the point where E/E0 underflows a double (e^-708): the collapse
// guard works in long double (it used to take T = 0 for a collapse at tau ~ 8200-9880).
TEST(Cli, LongCoolingRunOutlivesTheDoubleRangeOfTheEnergy) {
    const auto dir = scratch("long_cooling");
    const auto scene = write_scene(dir, R"([run]
tau_end = 10000.0
[system]
dimension = 2
N = 1000
phi = 0.05
epsilon = 0.1
[particles]
equilibration = 2.0
tc = 1e-6
[observables]
series_dtau = 500.0
)");
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "out");
    EXPECT_LT(s["ln_energy_ratio"].get<double>(), -708.0);
    EXPECT_EQ(s["overlaps"].get<long>(), 0);
}

TEST(Cli, DispersionPrintsJsonWithThresholdsAndBoxTimes) {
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

TEST(Cli, ContinuumSceneWritesFieldsXdmfAndSummary) {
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
    // Energy balance of physics.md section 8 within the integrator's tolerance: the residual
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
TEST(Cli, ContinuumRestartContinuesBitwise) {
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

// Equilibrium noise as the spectra see it: S_nn = 1/C_n (elastic Enskog, Henderson chi) and
// S_par = S_perp = 1 in units of T_H, within the statistical error of ~2000 modes.
TEST(Cli, ContinuumNoiseHasTheEquilibriumStructureFactors) {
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

// A coupled scene end to end: particles to tau_end, the continuum from their fields at tau_0,
// the comparison; the hand-over conserves the energy, and bad coupling keys are refused.
TEST(Cli, CoupledSceneRunsBothAndCompares) {
    const auto dir = scratch("coupled_scene");
    const std::string text = R"([run]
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

// run.realisations: members with consecutive seeds as separate processes, then the ensemble
// average with standard errors.
TEST(Cli, EnsembleRunsMembersWithTheirOwnSeedsAndAverages) {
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
TEST(Cli, EnsembleTransverseSpectrumFollowsTheLinearTheory) {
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
} // namespace

// Fluctuating hydrodynamics at alpha = 1 keeps the equilibrium statistics (physics.md section
// 3): S_nn = 1/C_n and S_par = S_perp = 1 (in units of T) at every resolved shell the filter
// leaves alone, within four standard errors of an 8-member ensemble averaged over two frames.
TEST(Cli, FluctuatingHydrodynamicsKeepsEquilibriumStatistics) {
    const auto dir = scratch("fluct_eq");
    const auto scene = write_scene(dir, fluctuating_scene(1.0, 20.0, "[0.0, 10.0, 20.0]"));
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string(), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto rows = ensemble_spectra(dir / "out" / "ensemble_continuum_spectra.csv");
    const granflow::physics::GasModel elastic{2, 1.0,
                                              granflow::physics::TransportModel::elastic_enskog};
    const double s0 = 1.0 / elastic.compressibility(0.25);
    // Shells 2-12 (k below 3/4 of k_max: filter factor above 0.998), frames tau = 10 and 20.
    double nn = 0, perp = 0, var_nn = 0, var_perp = 0, count = 0;
    for (long t : {10L, 20L})
        for (std::size_t m = 1; m < 12; ++m) {
            const auto& row = rows.at(t)[m];
            perp += row[1];
            var_perp += row[2] * row[2];
            nn += row[3];
            var_nn += row[4] * row[4];
            count += 1;
        }
    EXPECT_NEAR(perp / count, 1.0, 4 * std::sqrt(var_perp) / count);
    EXPECT_NEAR(nn / count, s0, 4 * std::sqrt(var_nn) / count) << "1/C_n = " << s0;
}

// In the cooling gas (alpha = 0.975, where the shear threshold k_perp = 0.130 lies at shell
// 8.2 of this box) the noise keeps S_perp above threshold at the noisy linear theory's
// S_eq [k^2 - k_perp^2 e^{2 z_perp tau}]/(k^2 - k_perp^2) (physics.md section 5), which
// saturates above S_eq, where the deterministic solver decays as e^{2 z_perp tau}.
TEST(Cli, FluctuatingTransverseSpectrumSaturatesAsTheNoisyLinearTheory) {
    const auto dir = scratch("fluct_cool");
    const auto scene = write_scene(dir, fluctuating_scene(0.975, 60.0, "[0.0, 60.0]"));
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "noisy").string(), dir).code, 0);
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "det").string() +
                      " --set continuum.fluctuating=false --set continuum.integrator=\"erk3\"" +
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

// granflow tradeoff: one run per setting, cost and error against the finest one, the Pareto
// front; the reference's own error is zero and a coarser grid's is not.
TEST(Cli, TradeoffMeasuresCostAndErrorPerSetting) {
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
    EXPECT_TRUE(fs::exists(dir / "out" / "tradeoff.md"));
}

TEST(Cli, EveryShippedSceneIsValid) {
    // Each scene in cases/ parses, passes validation and starts (run very briefly).
    const auto dir = scratch("cases");
    int checked = 0;
    for (const auto& entry :
         fs::recursive_directory_iterator(fs::path(GRANFLOW_SOURCE_DIR) / "cases")) {
        if (entry.path().extension() != ".toml") continue;
        std::ifstream in(entry.path());
        std::stringstream ss;
        ss << in.rdbuf();
        const bool continuum = ss.str().find("\"continuum\"") != std::string::npos;
        const bool coupled = ss.str().find("\"coupled\"") != std::string::npos;
        std::string sets = " --set run.tau_end=0.2 --set observables.fields_tau=[] --set "
                           "observables.series_dtau=0.1";
        if (continuum || coupled) sets += " --set continuum.grid=16";
        if (coupled) sets += " --set coupling.tau_0=0.1";
        if (!continuum)
            sets += " --set observables.histogram_tau=[] --set observables.snapshot_tau=[] "
                    "--set particles.equilibration=0.2";
        const auto r =
            run("run " + entry.path().string() + " --out " + (dir / "out").string() + sets, dir);
        EXPECT_EQ(r.code, 0) << entry.path() << ": " << r.err;
        ++checked;
    }
    EXPECT_GE(checked, 10);
}

TEST(Cli, InterruptWritesCompleteOutputsAndExits130) {
    const auto dir = scratch("interrupt");
    const auto scene = write_scene(dir, std::string(kTiny));
    const std::string cmd =
        "sh -c '" + std::string(GRANFLOW_EXE) + " run " + scene.string() + " --out " +
        (dir / "out").string() +
        " --quiet --set run.tau_end=100000 --set system.N=20000 --set system.phi=0.25 "
        "> /dev/null 2>&1 & pid=$!; sleep 1.5; kill -INT $pid; wait $pid'";
    const int status = std::system(cmd.c_str());
    EXPECT_EQ(WEXITSTATUS(status), 130);
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["stop_reason"].get<std::string>(), "interrupted by a signal");
    EXPECT_GT(s["tau"].get<double>(), 0.0);
    EXPECT_LT(s["tau"].get<double>(), 100000.0);
    auto f = granflow::h5::File::open((dir / "out" / "particles.h5").string());
    EXPECT_TRUE(f.root().exists("observables/tau/value"));
    expect_no_temporaries(dir / "out");
}

// The continuum stops on a signal after the step it arrives in, even when the next output is
// far away, and writes complete outputs up to its last output.
TEST(Cli, ContinuumInterruptStopsPromptly) {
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
                            " --out " + (dir / "out").string() +
                            " --quiet > /dev/null 2>&1 & pid=$!; sleep 1.5; kill -INT $pid; "
                            "wait $pid'";
    const int status = std::system(cmd.c_str());
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(WEXITSTATUS(status), 130);
    EXPECT_LT(wall, 10.0); // not the hours to the next series point
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["status"].get<std::string>(), "interrupted by a signal");
    EXPECT_TRUE(fs::exists(dir / "out" / "continuum.h5"));
    expect_no_temporaries(dir / "out");
}

// particles.tc_relative: the TC duration in mean free times keeps acting as the gas cools,
// where a fixed real duration fades (ε = 0.5, φ = 0.4: E falls by e^-15 in 40 collisions).
TEST(Cli, RelativeTcKeepsActingAsTheGasCools) {
    const auto dir = scratch("tc_relative");
    const auto scene = write_scene(dir, R"([run]
tau_end = 40.0
[system]
dimension = 2
N = 2000
phi = 0.4
epsilon = 0.5
seed = 1
[particles]
equilibration = 2.0
tc = 0.05
[observables]
series_dtau = 20.0
)");
    auto counts = [&](const std::string& relative) {
        const auto out = dir / ("out_" + relative);
        EXPECT_EQ(run("run " + scene.string() + " --out " + out.string() +
                          " --set particles.tc_relative=" + relative,
                      dir)
                      .code,
                  0);
        auto f = granflow::h5::File::open((out / "particles.h5").string());
        const auto v = f.root().group("observables/tc_collisions").read_doubles("value");
        return std::make_pair(v.at(1) - v.at(0), v.at(2) - v.at(1)); // tau 0-20, 20-40
    };
    const auto [rel_first, rel_second] = counts("true");
    const auto [abs_first, abs_second] = counts("false");
    EXPECT_GT(rel_first, 0.0);
    EXPECT_GT(rel_second, rel_first); // relative: as effective later as earlier
    EXPECT_LT(abs_second, abs_first); // fixed real time: fades as the collision time grows
}

// A closed box with specular walls: at alpha = 1 the energy is kept to round-off, no pair
// overlaps, every centre stays within [0.5, L - 0.5], and the walls are hit.
TEST(Cli, ElasticWallsKeepEnergyAndConfineTheParticles) {
    const auto dir = scratch("walls");
    const auto scene = write_scene(dir, R"([run]
tau_end = 100.0
[system]
dimension = 2
N = 2000
L = 80.0
alpha = 1.0
seed = 2
[particles]
equilibration = 0.0
[boundary]
kind = "box"
[observables]
series_dtau = 10.0
snapshot_tau = [100.0]
)");
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "out").string(), dir).code, 0);
    const auto s = summary(dir / "out");
    EXPECT_NEAR(s["energy_ratio"].get<double>(), 1.0, 1e-10);
    EXPECT_EQ(s["overlaps"].get<long>(), 0);
    EXPECT_GT(s["wall_hits"].get<long>(), 1000);
    auto f = granflow::h5::File::open((dir / "out" / "particles.h5").string());
    const auto r = f.root().group("particles/all/position").read_doubles("value");
    double lo = 1e9, hi = -1e9;
    for (double x : r) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
    }
    EXPECT_GE(lo, 0.5 - 1e-9);
    EXPECT_LE(hi, 80.0 - 0.5 + 1e-9);
    // The walls' mechanical pressure (normal momentum per time and wall length) is the
    // equation of state's: between Henderson's n T p*(n) at the two densities that bracket the
    // bulk, N/L^2 and N/(L - 1)^2 (centres fill (L - 1)^2; the walls' contact layers hold the
    // rest). Measured +1% above the first and 2% below the second.
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "pressure").string() +
                      " --set run.tau_end=400 --set system.N=4000 --set system.L=113.0",
                  dir)
                  .code,
              0);
    {
        auto g = granflow::h5::File::open((dir / "pressure" / "particles.h5").string());
        const auto obs = g.root().group("observables/wall_impulse");
        granflow::h5::Dims dims;
        const auto J = obs.read_doubles("value", &dims);
        const auto t = obs.read_doubles("time");
        const auto E = g.root().group("observables/wall_energy").read_doubles("value");
        const std::size_t last = t.size() - 1, first = t.size() / 4;
        double force = 0;
        for (std::size_t w = 0; w < 4; ++w) {
            force += std::abs(J[last * 4 + w] - J[first * 4 + w]) / (t[last] - t[first]) / 4;
            EXPECT_EQ(E[last * 4 + w], 0.0); // specular walls exchange no energy
        }
        const double P = force / 113.0;
        auto henderson = [](double n) {
            const double phi = n * std::numbers::pi / 4;
            return n * (1 + 2 * phi * (1 - 7 * phi / 16) / ((1 - phi) * (1 - phi)));
        };
        EXPECT_GT(P, henderson(4000.0 / (113.0 * 113.0)));
        EXPECT_LT(P, henderson(4000.0 / (112.0 * 112.0)));
    }
    // The inelastic gas cools in the box as well.
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "cool").string() +
                      " --set system.alpha=0.9 --set particles.tc=1e-6",
                  dir)
                  .code,
              0);
    EXPECT_LT(summary(dir / "cool")["energy_ratio"].get<double>(), 1e-3);
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set boundary.kind=\"tube\"",
                   dir, "boundary.kind");
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set boundary.wall_temperature=[1.0,2.0]",
                   dir, "boundary.wall_temperature");
    expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() +
                       " --set boundary.wall_temperature=-1.0",
                   dir, "boundary.wall_temperature");
}

// A channel: specular walls at x = 0 and x = L, periodic along y. At alpha = 1 the energy and
// the tangential (y) momentum are kept to round-off, the centres stay within [0.5, L - 0.5]
// across the walls and fill the periodic direction; inelastic, the y momentum is still kept.
TEST(Cli, ChannelWallsKeepEnergyAndTangentialMomentum) {
    const auto dir = scratch("channel");
    const auto scene = write_scene(dir, R"([run]
tau_end = 100.0
[system]
dimension = 2
N = 2000
L = 80.0
alpha = 1.0
seed = 5
[particles]
equilibration = 2.0
[boundary]
kind = "channel"
[observables]
series_dtau = 10.0
snapshot_tau = [100.0]
)");
    for (const std::string alpha : {"1.0", "0.9"}) {
        const auto out = dir / ("a" + alpha);
        ASSERT_EQ(run("run " + scene.string() + " --out " + out.string() +
                          " --set system.alpha=" + alpha + " --set particles.tc=1e-6",
                      dir)
                      .code,
                  0);
        const auto s = summary(out);
        EXPECT_EQ(s["overlaps"].get<long>(), 0);
        EXPECT_GT(s["wall_hits"].get<long>(), 1000);
        EXPECT_EQ(s["boundary"].get<std::string>(), "channel");
        if (alpha == "1.0") {
            EXPECT_NEAR(s["energy_ratio"].get<double>(), 1.0, 1e-10);
        }
        auto f = granflow::h5::File::open((out / "particles.h5").string());
        const auto r = f.root().group("particles/all/position").read_doubles("value");
        double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
        for (std::size_t i = 0; i < r.size(); ++i) {
            lo[i % 2] = std::min(lo[i % 2], r[i]);
            hi[i % 2] = std::max(hi[i % 2], r[i]);
        }
        EXPECT_GE(lo[0], 0.5 - 1e-9);
        EXPECT_LE(hi[0], 80.0 - 0.5 + 1e-9);
        EXPECT_LT(lo[1], 0.5); // the periodic direction is filled to its ends
        EXPECT_GT(hi[1], 79.5);
        const auto p = f.root().group("observables/momentum").read_doubles("value");
        const auto W = f.root().group("observables/wall_energy").read_doubles("value");
        const std::size_t frames = p.size() / 2;
        EXPECT_EQ(W.size(), 2 * frames); // two walls
        // sum of |v| ~ N sqrt(2): round-off on the y momentum stays near 1e-16 of that
        for (std::size_t i = 0; i < frames; ++i) EXPECT_NEAR(p[2 * i + 1], p[1], 1e-9) << i;
        if (alpha == "1.0") {
            EXPECT_EQ(W[2 * frames - 1] + W[2 * frames - 2], 0.0);
        }
    }
    // Thermal walls across the channel: at alpha = 1 the gas relaxes towards T_w = 2.
    const auto hot = dir / "hot";
    ASSERT_EQ(run("run " + scene.string() + " --out " + hot.string() +
                      " --set boundary.wall_temperature=2.0 --set run.tau_end=600.0"
                      " --set system.N=500 --set system.L=40.0 --set particles.equilibration=0.0",
                  dir)
                  .code,
              0);
    // E0/N = T0 = 1 (no equilibration), so the heat per particle is E/E0 - 1; the final E of
    // N = 500 disks fluctuates by about 2/sqrt(500) = 9%.
    EXPECT_NEAR(summary(hot)["energy_ratio"].get<double>(), 2.0, 0.3);
    EXPECT_NEAR(summary(hot)["wall_heat_per_particle"].get<double>(),
                summary(hot)["energy_ratio"].get<double>() - 1.0, 1e-9);
}

// The continuum between walls from a scene: thermal channel with the jump, outputs (fields at
// the collocation points, channel profiles, heat and energy-balance series, summary), and
// clear refusals of what it does not do.
TEST(Cli, ContinuumChannelSceneRunsAndRefusesWhatItCannotDo) {
    const auto dir = scratch("wall_continuum");
    const auto scene =
        fs::path(GRANFLOW_SOURCE_DIR) / "cases" / "walls" / "thermal_channel_continuum.toml";
    const auto r = run("run " + scene.string() + " --out " + (dir / "out").string() +
                           " --set run.tau_end=40.0 --set observables.fields_tau=[0.0,40.0]",
                       dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = summary(dir / "out");
    EXPECT_EQ(s["boundary"].get<std::string>(), "channel");
    EXPECT_EQ(s["scaling"].get<std::string>(), "fixed");
    EXPECT_LT(s["mass_drift"].get<double>(), 1e-12);
    EXPECT_LT(s["energy_balance_residual"].get<double>(), 1e-6);
    EXPECT_GT(s["wall_heat_per_particle"].get<double>(), 0.0); // the walls heat the cooling gas
    EXPECT_TRUE(fs::exists(dir / "out" / "continuum.xdmf"));   // 2DRectMesh on the points
    auto f = granflow::h5::File::open((dir / "out" / "continuum.h5").string());
    granflow::h5::Dims dims;
    f.root().group("profiles/T").read_doubles("value", &dims);
    EXPECT_EQ(dims, (granflow::h5::Dims{2, 33}));
    const auto x = f.root().group("grid").read_doubles("x");
    ASSERT_EQ(x.size(), 33u);
    EXPECT_EQ(x.front(), 0.0);
    EXPECT_NEAR(x.back(), 59.0, 1e-9);
    for (const auto& [set, key] : std::vector<std::pair<std::string, std::string>>{
             {"continuum.grid=5", "continuum.grid"},
             {"system.dimension=3", "system.dimension"},
             {"continuum.initial.kind=\"file\"", "continuum.initial.kind"},
             {"boundary.wall_temperature=[1.0,1.0,1.0]", "boundary.wall_temperature"},
             {"continuum.integrator=\"srk3\"", "continuum.integrator"}})
        expect_refused("run " + scene.string() + " --out " + (dir / "bad").string() + " --set " +
                           set,
                       dir, key);
}

// Thermal walls at alpha = 1 relax the gas to T_w with a Maxwellian velocity distribution:
// time averages after relaxation of E/E0 (T/T0) and of a2, and the heat the walls gave is
// exactly the energy gained.
TEST(Cli, ThermalWallsRelaxTheGasToTheirTemperature) {
    const auto dir = scratch("thermal_walls");
    const auto scene = write_scene(dir, R"([run]
tau_end = 600.0
[system]
dimension = 2
N = 500
L = 40.0
alpha = 1.0
seed = 4
[particles]
equilibration = 0.0
[boundary]
kind = "box"
wall_temperature = 2.0
[observables]
series_dtau = 10.0
)");
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "out").string(), dir).code, 0);
    const auto s = summary(dir / "out");
    // 2D, T0 = 1: E0/N = 1, so the heat per particle is E/E0 - 1.
    EXPECT_NEAR(s["wall_heat_per_particle"].get<double>(), s["energy_ratio"].get<double>() - 1,
                1e-9);
    EXPECT_EQ(s["overlaps"].get<long>(), 0);
    auto f = granflow::h5::File::open((dir / "out" / "particles.h5").string());
    const auto tau = f.root().group("observables/tau").read_doubles("value");
    const auto E = f.root().group("observables/energy_ratio").read_doubles("value");
    const auto a2 = f.root().group("observables/a2").read_doubles("value");
    double mE = 0, mE2 = 0, ma = 0, n = 0;
    for (std::size_t i = 0; i < tau.size(); ++i)
        if (tau[i] >= 150) {
            mE += E[i];
            mE2 += E[i] * E[i];
            ma += a2[i];
            n += 1;
        }
    mE /= n;
    ma /= n;
    // Total kinetic energy of N = 500 disks fluctuates by 1/sqrt(N) = 4.5%; successive
    // points 10 collisions apart are correlated, so allow 4 sigma of single points / sqrt(n/5).
    const double sd = std::sqrt(mE2 / n - mE * mE);
    EXPECT_NEAR(mE, 2.0, 4 * sd / std::sqrt(n / 5)) << mE << " +- " << sd;
    EXPECT_NEAR(ma, 0.0, 0.03) << "a2 of a Maxwellian is 0";
    // The four walls' energies add up to the heat (per particle in the summary, N = 500).
    const auto W = f.root().group("observables/wall_energy").read_doubles("value");
    const std::size_t last = tau.size() - 1;
    double heat = 0;
    for (std::size_t w = 0; w < 4; ++w) heat += W[last * 4 + w];
    EXPECT_NEAR(heat / 500, s["wall_heat_per_particle"].get<double>(), 1e-9);
    // One thermal wall (x = 0) and three specular ones: only that wall exchanges energy.
    ASSERT_EQ(run("run " + scene.string() + " --out " + (dir / "one").string() +
                      " --set boundary.wall_temperature=[2.0,0.0,0.0,0.0]",
                  dir)
                  .code,
              0);
    auto g = granflow::h5::File::open((dir / "one" / "particles.h5").string());
    const auto W1 = g.root().group("observables/wall_energy").read_doubles("value");
    const std::size_t end = W1.size() / 4 - 1;
    EXPECT_GT(W1[end * 4 + 0], 0.0);
    for (std::size_t w = 1; w < 4; ++w) EXPECT_EQ(W1[end * 4 + w], 0.0);
}

TEST(Cli, ContinuumStartsFromTheParticlesCoarseGrainedFields) {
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
    // A grid that does not match the file is refused, naming the key.
    const auto bad = run("run " + (dir / "c.toml").string() + " --out " + (dir / "bad").string() +
                             " --set continuum.grid=32",
                         dir);
    EXPECT_EQ(bad.code, 2);
    EXPECT_NE(bad.err.find("continuum.grid"), std::string::npos) << bad.err;
}
