// Two builds of the particle engine in one program, run in alternating chunks from the same
// state: the way to compare them on a shared, noisy machine. Runs of two programs one after
// the other, or at the same time on the two cores, differ by 5-40 % from minute to minute
// here (one core can be far slower than the other); chunks of a fraction of a second, taken
// in turn (A B, B A, A B, ...), see the same machine, and both engines do the same work when
// their trajectories agree, which the program checks at the end. Not a test: it never fails.
//
// Built by scripts/engine_ab.sh, which compiles engine_ab_runner.cpp once per source tree:
//   engine_ab D N phi alpha [chunk chunks]
// D = 2 or 3; N particles at volume fraction phi, 1 collision per particle of elastic
// equilibration, then restitution alpha; chunks of `chunk` collisions per particle (0.5),
// `chunks` of them for each build (16). Prints ns per collision of A and B and the median,
// lowest and highest ratio B/A over the chunk pairs.

#include "granflow/physics/kinetic_theory.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#define ENGINE_AB_INTERFACE(NS)                                                                    \
    namespace NS {                                                                                 \
    void generate(int, std::size_t, double, std::uint64_t, std::vector<double>&,                   \
                  std::vector<double>&);                                                           \
    void* create(int, double, const std::vector<double>&, const std::vector<double>&, double,      \
                 double);                                                                          \
    void run(int, void*, std::uint64_t);                                                           \
    std::vector<double> state(int, void*);                                                         \
    void destroy(int, void*);                                                                      \
    }
ENGINE_AB_INTERFACE(build_a)
ENGINE_AB_INTERFACE(build_b)

int main(int argc, char** argv) {
    if (argc != 5 && argc != 7) {
        std::fprintf(stderr, "usage: engine_ab D N phi alpha [chunk chunks]\n");
        return 2;
    }
    const int D = std::atoi(argv[1]);
    const long N = std::atol(argv[2]);
    const double phi = std::atof(argv[3]), alpha = std::atof(argv[4]);
    const double chunk = argc == 7 ? std::atof(argv[5]) : 0.5;
    const int chunks = argc == 7 ? std::atoi(argv[6]) : 16;
    if ((D != 2 && D != 3) || N < 100 || !(phi > 0.0 && phi < 0.6) ||
        !(alpha > 0.0 && alpha <= 1.0) || !(chunk > 0.0) || chunks < 1) {
        std::fprintf(stderr, "engine_ab: D = 2 or 3, N >= 100, phi in (0, 0.6), alpha in (0, 1], "
                             "chunk > 0, chunks >= 1\n");
        return 2;
    }
    const double L =
        std::pow(static_cast<double>(N) / granflow::physics::number_density(D, phi), 1.0 / D);
    std::vector<double> r, v;
    build_b::generate(D, static_cast<std::size_t>(N), L, 11, r, v);
    void* a = build_a::create(D, L, r, v, 1.0, alpha);
    void* b = build_b::create(D, L, r, v, 1.0, alpha);
    const auto step = static_cast<std::uint64_t>(chunk * static_cast<double>(N) / 2.0);
    std::vector<double> ns_a, ns_b, ratio;
    for (int c = 1; c <= chunks; ++c) {
        for (int k = 0; k < 2; ++k) {
            const bool is_a = (c % 2 == 1) == (k == 0); // A B, then B A, ...
            const auto t0 = std::chrono::steady_clock::now();
            (is_a ? build_a::run : build_b::run)(D, is_a ? a : b, c * step);
            const double s =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            (is_a ? ns_a : ns_b).push_back(s * 1e9 / static_cast<double>(step));
        }
        ratio.push_back(ns_b.back() / ns_a.back());
    }
    auto median = [](std::vector<double> x) {
        std::sort(x.begin(), x.end());
        return x[x.size() / 2];
    };
    const bool same = build_a::state(D, a) == build_b::state(D, b);
    std::printf("D=%d N=%ld phi=%.3f alpha=%.3f: A %.1f ns/collision, B %.1f (medians of %d "
                "chunks); B/A median %.3f, range %.3f-%.3f; same trajectory: %s\n",
                D, N, phi, alpha, median(ns_a), median(ns_b), chunks, median(ratio),
                *std::min_element(ratio.begin(), ratio.end()),
                *std::max_element(ratio.begin(), ratio.end()), same ? "yes" : "no");
    build_a::destroy(D, a);
    build_b::destroy(D, b);
    return 0;
}
