// Particle-engine benchmark: prints collisions per second and cost per collision (medians over
// repeats measured in this run) and memory per particle. Not a test: it never fails on speed.
//
//   particle_bench [--repeat R] [--quick] [--large]
//
// Systems (docs/physics.md units): the hcs_fig1 system (2D, N = 20000, L = 253, epsilon = 0.025)
// before clustering (tau 0-100) and after (tau 300-400); 3D, N = 32000, phi = 0.25 and 0.45,
// elastic; 2D, phi = 0.245, elastic at N = 10^3 ... 10^6 (10^7 with --large), with the cost per
// collision relative to N = 10^4's in the same run; the setup of N = 10^6 (positions,
// velocities, engine) and 10 collisions per particle of its equilibration.

#include "engine.hpp"
#include "initial_state.hpp"

#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/random.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

using namespace granflow;
using namespace granflow::particle;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

long peak_rss_kb() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
    return -1;
}

template <int D>
Engine<D> make_engine(std::size_t N, double L, double alpha, std::uint64_t seed,
                      double equilibration, double cell_width = 0.0) {
    Random rng(seed);
    auto r = random_positions<D>(N, L, rng);
    auto v = maxwellian_velocities<D>(N, 1.0, rng);
    EngineOptions opt;
    opt.alpha = 1.0;
    opt.cell_width = cell_width;
    Engine<D> e(L, r, v, opt);
    e.run_until_collisions(static_cast<std::uint64_t>(equilibration * N / 2));
    e.set_alpha(alpha);
    e.reset_clock();
    return e;
}

// Collisions per second while tau goes from tau0 to tau1.
template <int D>
double rate_between(Engine<D>& e, double tau0, double tau1) {
    const std::size_t N = e.size();
    e.run_until_collisions(static_cast<std::uint64_t>(tau0 * N / 2));
    const auto c0 = e.collisions();
    const auto t0 = std::chrono::steady_clock::now();
    e.run_until_collisions(static_cast<std::uint64_t>(tau1 * N / 2));
    return static_cast<double>(e.collisions() - c0) / seconds_since(t0);
}

} // namespace

int main(int argc, char** argv) {
    int repeat = 3;
    bool quick = false, large = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--quick"))
            quick = true;
        else if (!std::strcmp(argv[i], "--large"))
            large = true;
        else {
            std::fprintf(stderr, "usage: particle_bench [--repeat R] [--quick] [--large]\n");
            return 2;
        }
    }
    std::printf("# granflow particle benchmark (one core, medians of %d runs)\n", repeat);

    {
        std::vector<double> before, after;
        double tc_frac = 0;
        for (int r = 0; r < repeat; ++r) {
            auto e = make_engine<2>(20000, 253.0, 0.975, 1 + r, 5.0);
            before.push_back(rate_between(e, 0.0, 100.0));
            if (quick) continue;
            e.run_until_collisions(300 * 20000 / 2);
            after.push_back(rate_between(e, 300.0, 400.0));
            tc_frac = e.energy_ratio();
        }
        std::printf("hcs_fig1 (2D N=20000 L=253 eps=0.025) tau 0-100   : %.3f M coll/s\n",
                    median(before) * 1e-6);
        if (!quick)
            std::printf("hcs_fig1 (2D N=20000 L=253 eps=0.025) tau 300-400 : %.3f M coll/s  "
                        "(E/E0 at tau 400 = %.3g)\n",
                        median(after) * 1e-6, tc_frac);
    }
    for (double phi : {0.25, 0.45}) {
        std::vector<double> rates;
        const double L = std::cbrt(32000 / physics::number_density(3, phi));
        for (int r = 0; r < repeat; ++r) {
            // phi = 0.45 starts from a diluted lattice (initial_state.hpp): melt it longer.
            auto e = make_engine<3>(32000, L, 1.0, 7 + r, phi > 0.3 ? 10.0 : 2.0);
            rates.push_back(rate_between(e, 0.0, quick ? 10.0 : 40.0));
        }
        std::printf("3D N=32000 phi=%.2f elastic                       : %.3f M coll/s\n", phi,
                    median(rates) * 1e-6);
    }
    std::printf("\n%10s %12s %14s %16s %12s\n", "N", "M coll/s", "ns/collision", "vs N = 10^4",
                "bytes/part");
    std::vector<std::size_t> sizes{1000, 10000, 100000, 1000000};
    if (large) sizes.push_back(10000000);
    double cost_1e4 = 0.0;
    for (std::size_t N : sizes) {
        if (quick && N > 100000) break;
        const double L = std::sqrt(N / physics::number_density(2, 0.245));
        std::vector<double> rates;
        std::size_t bytes = 0;
        const int reps = N >= 1000000 ? 1 : repeat;
        for (int r = 0; r < reps; ++r) {
            auto e = make_engine<2>(N, L, 1.0, 11 + r, 2.0);
            const double tau = std::max(4.0, 2e7 / N);
            rates.push_back(rate_between(e, 0.0, std::min(tau, 200.0)));
            bytes = e.memory_bytes();
        }
        const double cost = 1e9 / median(rates);
        if (N == 10000) cost_1e4 = cost;
        std::printf("%10zu %12.3f %14.1f %16.2f %12.1f\n", N, 1e3 / cost, cost,
                    cost_1e4 > 0 ? cost / cost_1e4 : 0.0, static_cast<double>(bytes) / N);
    }
    if (!quick) {
        // What a user waits for before a 10^6-disk run starts: the initial state, the engine
        // (Morton sort, first predictions) and 10 elastic collisions per particle.
        const std::size_t N = 1000000;
        const double L = std::sqrt(N / physics::number_density(2, 0.245));
        const auto t0 = std::chrono::steady_clock::now();
        Random rng(11);
        auto r = random_positions<2>(N, L, rng);
        auto v = maxwellian_velocities<2>(N, 1.0, rng);
        const double t_positions = seconds_since(t0);
        Engine<2> e(L, r, v, EngineOptions{});
        const double t_engine = seconds_since(t0);
        e.run_until_collisions(10 * N / 2);
        const double t_total = seconds_since(t0);
        std::printf("\nN=10^6 setup: positions and velocities %.2f s, engine %.2f s, "
                    "10 collisions per particle %.2f s: %.2f s in all\n",
                    t_positions, t_engine - t_positions, t_total - t_engine, t_total);
    }
    std::printf("\npeak resident memory: %.1f MB\n", peak_rss_kb() / 1024.0);
    return 0;
}
