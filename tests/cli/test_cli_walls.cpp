// The granflow program with walls: elastic and thermal walls for the particles and the
// continuum.

#include "cli.hpp"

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

// A closed box with specular walls: at alpha = 1 the energy is kept to round-off, no pair
// overlaps, every centre stays within [0.5, L - 0.5], and the walls are hit.
TEST(CliWalls, ElasticWallsKeepEnergyAndConfineTheParticles) {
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
TEST(CliWalls, ChannelWallsKeepEnergyAndTangentialMomentum) {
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
TEST(CliWalls, ContinuumChannelSceneRunsAndRefusesWhatItCannotDo) {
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
    EXPECT_TRUE(fs::exists(dir / "out" / "continuum.xdmf"));   // the collocation points as its mesh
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
TEST(CliWalls, ThermalWallsRelaxTheGasToTheirTemperature) {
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
