// The continuum's counterpart of the particles' TC model (continuum.tc, local_terms.hpp): a
// collision dissipates only if neither partner collided within t_c, t_c in mean free times at
// the gas's current temperature, which for Poisson collisions is the fraction exp(-2 t_c omega).
// Checked: the uniform gas's tendencies in both solvers against that formula (at any
// temperature and with a uniform flow, which raises the current temperature), the energy
// balance of a clustering run, and the closure against the particles' own TC model.

#include "channel_options.hpp"
#include "engine.hpp"
#include "initial_state.hpp"
#include "periodic_options.hpp"

#include "granflow/continuum/diagnosis.hpp"
#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/wall_hydrodynamics.hpp"
#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <sys/wait.h>

using namespace granflow;
using namespace granflow::continuum;
using namespace granflow::particle;

namespace {

HydroOptions periodic(double tc) {
    HydroOptions o = test_setup::periodic_box();
    o.tc = tc;
    return o;
}

spectral::RealField uniform(const Hydrodynamics& h, double value) {
    auto f = h.grid().real_field();
    for (double& x : f) x = value;
    return f;
}

} // namespace

// Uniform density, temperature theta (units of T_H) and flow U along x: the local collision
// rate is sqrt(theta) omega_H, the current temperature T_g = theta + U^2 (u~ in units of
// sqrt(2 T_H/m), d = 2), so the inelastic fraction is exp(-2 tc sqrt(theta/(theta + U^2))):
// d b/d tau_H = zeta* (1 - fraction sqrt(theta)), the dissipation rate (d/2) zeta* fraction
// theta^{3/2}, and the collision clock sqrt(theta) (every collision counts).
TEST(ContinuumTcModel, UniformGasDissipatesOnlyItsInelasticFraction) {
    for (double tc : {0.0, 0.05, 0.3})
        for (double theta : {1.0, 0.3, 2.5})
            for (double U : {0.0, 0.7}) {
                const Hydrodynamics h(periodic(tc));
                std::vector<double> y(h.size(), 0.0), f(h.size());
                h.from_real(uniform(h, std::log(theta)), 3, y.data());
                h.from_real(uniform(h, U), 1, y.data());
                h.rhs(y.data(), f.data());
                const double fraction = std::exp(-2 * tc * std::sqrt(theta / (theta + U * U)));
                const double zeta = h.zeta_star();
                spectral::RealField db;
                h.to_real(f.data(), 3, db);
                for (double x : db)
                    ASSERT_NEAR(x, zeta * (1 - fraction * std::sqrt(theta)), 1e-12)
                        << "tc " << tc << " theta " << theta << " U " << U;
                EXPECT_NEAR(f[h.clock_index()], std::sqrt(theta), 1e-13);
                EXPECT_NEAR(f[h.clock_index() + 1], zeta * fraction * std::pow(theta, 1.5), 1e-12);
            }
}

// The same in the wall-bounded solver: a channel between specular walls at rest, uniform
// theta (HCS units, as with specular walls), and between thermal walls (fixed T0 units).
TEST(ContinuumTcModel, WallSolverUsesTheSameFraction) {
    for (double tw : {0.0, 1.0}) {
        auto o = test_setup::channel(0.9, tw);
        o.grid = {16, 8};
        o.tc = 0.2;
        const WallHydrodynamics h(o);
        auto y = h.rest_state();
        const double theta = tw > 0 ? 1.0 : 0.4;
        for (std::size_t p = 0; p < h.points(); ++p) h.field(y.data(), 3)[p] = std::log(theta);
        std::vector<double> f(h.size());
        h.rhs(y.data(), f.data());
        const double fraction = std::exp(-2 * 0.2);
        const double hcs = tw > 0 ? 0.0 : 1.0; // the reference cools only in HCS units
        // Interior points (a thermal wall holds its b fixed).
        const std::size_t nx = static_cast<std::size_t>(h.axis(0).n);
        for (std::size_t p = 0; p < h.points(); ++p) {
            if (p % nx == 0 || p % nx == nx - 1) continue;
            ASSERT_NEAR(f[3 * h.points() + p], h.zeta_star() * (hcs - fraction * std::sqrt(theta)),
                        1e-11)
                << "T_w " << tw << " point " << p;
        }
        EXPECT_NEAR(f[4 * h.points() + 1], h.zeta_star() * fraction * std::pow(theta, 1.5), 1e-11);
    }
}

// A clustering run with tc: the dissipation integrated beside the fields still closes the
// energy balance, and less energy is lost than without the TC model.
TEST(ContinuumTcModel, ClusteringRunKeepsItsEnergyBalance) {
    namespace fs = std::filesystem;
    const fs::path dir =
        fs::temp_directory_path() / ("granflow_tc_model_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    double ln_e[2];
    for (int with = 0; with < 2; ++with) {
        const fs::path scene = dir / ("s" + std::to_string(with) + ".toml");
        std::ofstream(scene) << "[run]\nkind = \"continuum\"\ntau_end = 60\n[system]\n"
                                "dimension = 2\nL = 200\nphi = 0.25\nepsilon = 0.1\nseed = 1\n"
                                "[continuum]\ngrid = 32\ntc = "
                             << (with ? 0.2 : 0.0)
                             << "\n[continuum.initial]\nkind = \"noise\"\namplitude = 1\n"
                                "smoothing = 8\n";
        const fs::path out = dir / ("o" + std::to_string(with));
        const std::string cmd = std::string(GRANFLOW_EXE) + " run " + scene.string() + " --out " +
                                out.string() + " --quiet";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
        const auto s = nlohmann::json::parse(std::ifstream(out / "summary.json"));
        EXPECT_LT(std::abs(s["energy_balance_residual"].get<double>()), 1e-5);
        EXPECT_LT(std::abs(s["mass_drift"].get<double>()), 1e-12);
        ln_e[with] = s["ln_energy_ratio"].get<double>();
    }
    // 60 collisions per particle at zeta* ~ 0.1 (inelastic fraction 0.67 with tc = 0.2).
    EXPECT_GT(ln_e[1] - ln_e[0], 1.0) << ln_e[0] << " " << ln_e[1];
}

// The closure against the particles' TC model (particles.tc_relative): in a homogeneous
// cooling gas the measured fraction of collisions made elastic against 1 - exp(-2 tc). The
// closure is mean-field (Poisson free times at one rate, where faster disks collide more often
// and recollisions correlate them); measured 3-5 % below it at phi = 0.05-0.5 (4000 disks,
// 40000 collisions, standard error ~2 %), hence the 10 % bound.
TEST(ContinuumTcModel, ClosureMatchesTheParticlesTcFraction) {
    for (double tc : {0.05, 0.2}) {
        Random rng(7);
        const std::size_t N = 4000;
        const double L = std::sqrt(N / physics::number_density(2, 0.25));
        EngineOptions opt;
        opt.tc = tc;
        opt.tc_relative = true;
        Engine<2> e(L, random_positions<2>(N, L, rng), maxwellian_velocities<2>(N, 1.0, rng), opt);
        e.run_until_collisions(4 * N);
        e.set_alpha(0.9);
        e.reset_clock();
        e.run_until_collisions(10 * N);
        const auto& st = e.statistics();
        const double measured =
            static_cast<double>(st.tc_collisions) / static_cast<double>(st.collisions);
        const double closure = 1 - std::exp(-2 * tc);
        std::printf("tc %.2f: particles' elastic fraction %.4f, closure %.4f\n", tc, measured,
                    closure);
        EXPECT_NEAR(measured / closure, 1.0, 0.10);
    }
}

// A negative duration, and the TC model with the linearised equations (which have no
// collision rate to cap), are refused with one line naming the key.
TEST(ContinuumTcModel, BadDurationsAreRefused) {
    namespace fs = std::filesystem;
    const fs::path dir =
        fs::temp_directory_path() / ("granflow_tc_refused_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path scene = dir / "s.toml";
    std::ofstream(scene) << "[run]\nkind = \"continuum\"\ntau_end = 1\n[system]\ndimension = 2\n"
                            "L = 100\nphi = 0.25\nepsilon = 0.1\n[continuum]\ngrid = 16\n";
    for (const std::string set :
         {"continuum.tc=-0.1", "continuum.tc=0.1 --set continuum.equations=\"linearised\""}) {
        const fs::path err = dir / "err.txt";
        const std::string cmd = std::string(GRANFLOW_EXE) + " run " + scene.string() + " --out " +
                                (dir / "o").string() + " --quiet --set " + set + " 2> " +
                                err.string();
        const int status = std::system(cmd.c_str());
        EXPECT_EQ(WEXITSTATUS(status), 2) << cmd;
        std::ifstream in(err);
        std::string line, extra;
        std::getline(in, line);
        EXPECT_FALSE(std::getline(in, extra)) << "more than one line: " << extra;
        EXPECT_NE(line.find("continuum.tc"), std::string::npos) << line;
    }
}

// The step-collapse messages' notes: which cause they name for which last good state.
TEST(ContinuumDiagnosis, NotesNameTheCauseOfAStop) {
    EXPECT_NE(cluster_note(2, 0.9, 0.5, false).find("no divergence"), std::string::npos);
    EXPECT_NE(cluster_note(2, 0.85, 0.5, true).find("pole"), std::string::npos);
    EXPECT_NE(cluster_note(2, 0.8, 1e-3, true).find("froze"), std::string::npos);
    EXPECT_EQ(cluster_note(2, 0.5, 0.5, false), "");
    EXPECT_EQ(flow_note(1.9), "");
    EXPECT_NE(flow_note(3.0).find("supersonic"), std::string::npos);
    // With the cluster closure the notes name its keys.
    const ClosureInUse closure{true, true, 0.9069};
    EXPECT_NE(cluster_note(2, 0.95, 0.5, false, closure).find("continuum.packing_pressure"),
              std::string::npos);
    EXPECT_EQ(cluster_note(2, 0.88, 1e-3, false, closure), "");
    EXPECT_NE(flow_note(3.0, true).find("continuum.shock_viscosity"), std::string::npos);
    // Dilute limit: c^2 = 2 T/m in 2D, so M = |u~|/sqrt(theta) (u~ in sqrt(2 T_ref/m)).
    const physics::GasModel dilute{2, 0.9, physics::TransportModel::dilute};
    EXPECT_NEAR(mach_number(dilute, 0.1, 0.25, 4.0), 4.0, 1e-14);
}

// A stop at a thin, fast, cold stream names the Knudsen limit when the limit has taken most of
// the stream's transport there, and only then (cases/continuum/unstable.toml stopped so).
TEST(ContinuumDiagnosis, StopInAThinStreamNamesTheKnudsenLimit) {
    const physics::GasModel m{2, 0.9, physics::TransportModel::elastic_enskog};
    const double phi0 = 0.25;
    // Four points: three of the gas at rest, one thin (phi = 0.01), cold and fast (Mach ~ 16).
    const std::vector<double> a{0.1, 0.2, std::log(0.04), 0.0}, b{0.0, 0.0, std::log(0.015), 0.0},
        ux{0.0, 0.0, 2.0, 0.0}, uy{0.0, 0.0, 0.0, 0.0};
    const std::vector<const double*> u{ux.data(), uy.data()};
    auto where = [](std::size_t p) { return "point " + std::to_string(p); };
    auto message = [&](double knudsen_length) {
        const ClosureInUse closure{true, true, 0.9069, knudsen_length};
        return last_good_state(m, 2, phi0, 4, a.data(), b.data(), u, "T_H", where, closure);
    };
    // l/(c_K h) = chi(phi0)/(rho chi(phi) c_K h): about 40/(c_K h) at the thin point.
    const double x2 = m.chi(phi0) / (0.04 * m.chi(0.01) * 2.0);
    ASSERT_GT(x2, 10.0);
    EXPECT_NEAR(knudsen_cut(m, phi0, 0.01, 2.0), (1.0 + std::tanh(x2 - 1.0)) / x2, 1e-14);
    EXPECT_NE(message(2.0).find("continuum.knudsen_limit = 0"), std::string::npos);
    EXPECT_NE(message(2.0).find("max Mach number"), std::string::npos);
    // The limit off, or too wide to act at the thin point: no word of it.
    EXPECT_EQ(message(0.0).find("knudsen"), std::string::npos);
    EXPECT_EQ(message(100.0).find("knudsen"), std::string::npos);
    EXPECT_EQ(knudsen_cut(m, phi0, 0.01, 100.0), 1.0);
}
