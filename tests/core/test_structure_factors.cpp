// Shell-averaged structure factors of synthetic fields with known spectra.

#include "granflow/analysis/structure_factors.hpp"
#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace granflow::analysis;

namespace {
GridFields empty_fields(int d, int M, double L) {
    GridFields f;
    f.d = d;
    f.M = M;
    f.L = L;
    std::size_t np = 1;
    for (int a = 0; a < d; ++a) np *= static_cast<std::size_t>(M);
    f.n.assign(np, 0.0);
    f.g.assign(np * static_cast<std::size_t>(d), 0.0);
    return f;
}
} // namespace

// n = n0 (1 + A cos(k x)), g_y = B cos(k x): all of S_nn and S_perp in shell m, none in S_par;
// |delta n(+-k)| = n0 A V/2 exactly.
TEST(StructureFactors, SingleModesLandInTheirShellWithTheExactWeight) {
    const int M = 32, m = 3;
    const double L = 50.0, n0 = 0.4, A = 0.1, B = 0.05, V = L * L, N = n0 * V;
    auto f = empty_fields(2, M, L);
    for (int y = 0; y < M; ++y)
        for (int x = 0; x < M; ++x) {
            const double c = std::cos(2 * std::numbers::pi * m * x / M);
            const auto p = static_cast<std::size_t>(y * M + x);
            f.n[p] = n0 * (1 + A * c);
            f.g[2 * p + 1] = B * c;
        }
    const auto s = structure_factors(f, 1.0);
    for (std::size_t b = 0; b < s.k.size(); ++b) {
        const double modes = static_cast<double>(s.modes[b]);
        if (static_cast<int>(b) + 1 == m) {
            EXPECT_NEAR(s.nn[b], 2 * std::pow(n0 * A * V / 2, 2) / (modes * N), 1e-9 * s.nn[b]);
            EXPECT_NEAR(s.perp[b], 2 * std::pow(B * V / 2, 2) / (modes * N), 1e-9 * s.perp[b]);
        } else {
            EXPECT_LT(s.nn[b], 1e-20);
            EXPECT_LT(s.perp[b], 1e-20);
        }
        EXPECT_LT(s.par[b], 1e-20);
    }
    EXPECT_NEAR(s.k[0], 2 * std::numbers::pi / L, 1e-15);
}

// Ideal-gas particles binned on the grid: cell counts are independent Poisson variables, so
// S_nn = 1 at every k, S_par = S_perp = 1 (Maxwellian velocities at T), S_ee = d/2.
TEST(StructureFactors, IdealGasParticlesGiveTheFlatEquilibriumSpectra) {
    for (int d : {2, 3}) {
        const int M = d == 2 ? 64 : 16;
        const double L = 100.0, T = 1.7;
        const std::size_t N = d == 2 ? 200000 : 120000;
        auto f = empty_fields(d, M, L);
        f.energy.assign(f.n.size(), 0.0);
        granflow::Random rng(11 + d);
        const double cell = std::pow(L / M, d);
        for (std::size_t i = 0; i < N; ++i) {
            std::size_t p = 0, stride = 1;
            for (int a = 0; a < d; ++a) {
                p += stride * static_cast<std::size_t>(rng.uniform() * M);
                stride *= static_cast<std::size_t>(M);
            }
            double v2 = 0;
            f.n[p] += 1 / cell;
            for (int a = 0; a < d; ++a) {
                const double v = std::sqrt(T) * rng.normal();
                f.g[p * static_cast<std::size_t>(d) + static_cast<std::size_t>(a)] += v / cell;
                v2 += v * v;
            }
            f.energy[p] += 0.5 * v2 / cell;
        }
        const auto s = structure_factors(f, T);
        double nn = 0, par = 0, perp = 0, ee = 0, modes = 0;
        for (std::size_t b = 0; b < s.k.size(); ++b) {
            const double w = static_cast<double>(s.modes[b]);
            nn += w * s.nn[b];
            par += w * s.par[b];
            perp += w * s.perp[b];
            ee += w * s.ee[b];
            modes += w;
        }
        // Thousands of independent modes: statistical error ~ 1/sqrt(modes/2) < 3%.
        const double tol = 4.0 / std::sqrt(modes / 2);
        EXPECT_NEAR(nn / modes, 1.0, tol) << d;
        EXPECT_NEAR(par / modes, 1.0, tol) << d;
        EXPECT_NEAR(perp / modes, 1.0, tol) << d;
        EXPECT_NEAR(ee / modes, 0.5 * d, 0.5 * d * 2 * tol) << d;
    }
}
