// One build of the particle engine behind a plain interface, for tests/bench/engine_ab.cpp.
// scripts/engine_ab.sh compiles this file, engine.cpp and initial_state.cpp twice, once per
// source tree, with the namespace granflow renamed (-Dgranflow=...) and ENGINE_AB_BUILD naming
// the interface's namespace, so that two engines live in one program.
#include "engine.hpp"
#include "initial_state.hpp"

#include <cstdint>
#include <vector>

namespace ENGINE_AB_BUILD {
using namespace granflow::particle;

// Positions and velocities of N particles, flattened (D numbers each), from this build's
// generator: both engines then start from the same state.
void generate(int D, std::size_t N, double L, std::uint64_t seed, std::vector<double>& r,
              std::vector<double>& v) {
    granflow::Random rng(seed);
    auto flatten = [](const auto& in, std::vector<double>& out) {
        out.clear();
        for (const auto& x : in)
            for (double c : x) out.push_back(c);
    };
    if (D == 2) {
        flatten(random_positions<2>(N, L, rng), r);
        flatten(maxwellian_velocities<2>(N, 1.0, rng), v);
    } else {
        flatten(random_positions<3>(N, L, rng), r);
        flatten(maxwellian_velocities<3>(N, 1.0, rng), v);
    }
}

template <int D>
Engine<D>* make(double L, const std::vector<double>& r, const std::vector<double>& v,
                double equilibration, double alpha) {
    const std::size_t n = r.size() / D;
    std::vector<Vec<D>> rr(n), vv(n);
    for (std::size_t i = 0; i < n; ++i)
        for (int k = 0; k < D; ++k) {
            rr[i][k] = r[i * D + k];
            vv[i][k] = v[i * D + k];
        }
    auto* e = new Engine<D>(L, rr, vv, EngineOptions{});
    e->run_until_collisions(static_cast<std::uint64_t>(equilibration * n / 2));
    e->set_alpha(alpha);
    e->reset_clock();
    return e;
}

void* create(int D, double L, const std::vector<double>& r, const std::vector<double>& v,
             double equilibration, double alpha) {
    if (D == 2) return make<2>(L, r, v, equilibration, alpha);
    return make<3>(L, r, v, equilibration, alpha);
}

void run(int D, void* e, std::uint64_t collisions) {
    if (D == 2)
        static_cast<Engine<2>*>(e)->run_until_collisions(collisions);
    else
        static_cast<Engine<3>*>(e)->run_until_collisions(collisions);
}

// The state, for the check that both builds ran the same trajectory.
std::vector<double> state(int D, void* e) {
    std::vector<double> s;
    auto add = [&s](const auto& xs) {
        for (const auto& x : xs)
            for (double c : x) s.push_back(c);
    };
    if (D == 2) {
        add(static_cast<Engine<2>*>(e)->positions());
        add(static_cast<Engine<2>*>(e)->velocities());
    } else {
        add(static_cast<Engine<3>*>(e)->positions());
        add(static_cast<Engine<3>*>(e)->velocities());
    }
    return s;
}

void destroy(int D, void* e) {
    if (D == 2)
        delete static_cast<Engine<2>*>(e);
    else
        delete static_cast<Engine<3>*>(e);
}
} // namespace ENGINE_AB_BUILD
