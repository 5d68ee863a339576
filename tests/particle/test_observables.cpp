#include "observables.hpp"

#include "granflow/analysis/structure_factors.hpp"
#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granflow;
using namespace granflow::particle;

namespace {
struct Totals {
    double mass = 0, energy = 0;
    Vec<2> momentum{};
};
Totals field_totals(const CoarseFields& f) {
    Totals t;
    const double vc = std::pow(f.L / f.M, 2);
    for (std::size_t c = 0; c < f.n.size(); ++c) {
        t.mass += f.n[c] * vc;
        t.energy += f.n[c] * f.e[c] * vc;
        for (int k = 0; k < 2; ++k) t.momentum[k] += f.g[2 * c + k] * vc;
    }
    return t;
}
} // namespace

TEST(CoarseGraining, ConservesMassMomentumAndEnergyForBothKernels) {
    Random rng(1);
    const double L = 30.0;
    std::vector<Vec<2>> r(2000), v(2000);
    Totals direct;
    for (std::size_t i = 0; i < r.size(); ++i) {
        r[i] = {rng.uniform() * L, rng.uniform() * L};
        v[i] = {rng.normal() + 0.3, rng.normal()};
        direct.mass += 1;
        direct.energy += 0.5 * dot<2>(v[i], v[i]);
        for (int k = 0; k < 2; ++k) direct.momentum[k] += v[i][k];
    }
    for (const char* kernel : {"bin", "cic"}) {
        const auto f = coarse_grain<2>(r, v, L, 16, kernel);
        const auto t = field_totals(f);
        EXPECT_NEAR(t.mass, direct.mass, 1e-10) << kernel;
        EXPECT_NEAR(t.energy, direct.energy, 1e-9) << kernel;
        for (int k = 0; k < 2; ++k) EXPECT_NEAR(t.momentum[k], direct.momentum[k], 1e-10) << kernel;
        for (double T : f.T) EXPECT_GE(T, 0.0);
    }
}

TEST(CoarseGraining, TemperatureIsThePeculiarKineticEnergy) {
    // Two particles in one cell with velocities u +- w: u is the flow, T = w^2 in 2D... per
    // particle kinetic energy in the rest frame is w^2/2, so T = (2/d) w^2/2 = w^2/2.
    std::vector<Vec<2>> r{{0.2, 0.2}, {0.4, 0.3}}, v{{1.0 + 0.5, 2.0}, {1.0 - 0.5, 2.0}};
    const auto f = coarse_grain<2>(r, v, 10.0, 5, "bin");
    EXPECT_NEAR(f.n[0], 2.0 / 4.0, 1e-15);
    EXPECT_NEAR(f.g[0] / f.n[0], 1.0, 1e-15);
    EXPECT_NEAR(f.g[1] / f.n[0], 2.0, 1e-15);
    EXPECT_NEAR(f.T[0], 0.5 * 0.25, 1e-15);
    EXPECT_EQ(f.n[1], 0.0);
    EXPECT_EQ(f.T[1], 0.0);
}

// Block-averaging binned fields onto a grid r times coarser is binning on that grid: the
// continuum's start from a finer particle frame (analysis::block_average) takes the same
// sample as a particle run that binned on the continuum's grid.
TEST(CoarseGraining, BlockAverageOfBinnedFieldsIsBinningOnTheCoarseGrid) {
    Random rng(7);
    const double L = 24.0;
    std::vector<Vec<2>> r(3000), v(3000);
    for (std::size_t i = 0; i < r.size(); ++i) {
        r[i] = {rng.uniform() * L, rng.uniform() * L};
        v[i] = {rng.normal() + 0.2 * std::sin(r[i][1]), rng.normal()};
    }
    auto as_grid = [](const CoarseFields& f) {
        analysis::GridFields g;
        g.d = 2;
        g.M = f.M;
        g.L = f.L;
        g.n = f.n;
        g.g = f.g;
        for (std::size_t c = 0; c < f.n.size(); ++c) g.energy.push_back(f.n[c] * f.e[c]);
        return g;
    };
    const auto fine = coarse_grain<2>(r, v, L, 24, "bin");
    for (int factor : {2, 3, 4}) {
        const auto coarse = coarse_grain<2>(r, v, L, 24 / factor, "bin");
        const auto b = analysis::block_average(as_grid(fine), factor);
        ASSERT_EQ(b.M, 24 / factor);
        ASSERT_EQ(b.n.size(), coarse.n.size());
        const auto T = analysis::cell_temperature(b);
        for (std::size_t c = 0; c < coarse.n.size(); ++c) {
            EXPECT_NEAR(b.n[c], coarse.n[c], 1e-12) << factor << " " << c;
            for (int k = 0; k < 2; ++k)
                EXPECT_NEAR(b.g[2 * c + k], coarse.g[2 * c + k], 1e-12) << factor << " " << c;
            EXPECT_NEAR(b.energy[c], coarse.n[c] * coarse.e[c], 1e-11) << factor << " " << c;
            EXPECT_NEAR(T[c], coarse.T[c], 1e-11) << factor << " " << c;
        }
    }
    EXPECT_THROW(analysis::block_average(as_grid(fine), 5), std::invalid_argument);
}

TEST(VelocityHistogram, GaussianSampleGivesNormalisedMaxwellPdf) {
    Random rng(2);
    std::vector<Vec<2>> v(200000);
    for (auto& x : v) x = {rng.normal(), rng.normal()};
    const auto h = velocity_histogram<2>(v, 50, 3.0);
    double total = 0;
    for (double p : h.component_pdf) total += p * 6.0 / 50;
    EXPECT_NEAR(total, 1.0, 1e-3); // mass beyond |c| = 3 is 2e-4
    // Component pdf of c = v/v0 is exp(-c^2)/sqrt(pi); bin 25 covers c in [0, 0.12).
    const double expected = std::erf(0.12) / 2 / 0.12;
    EXPECT_NEAR(h.component_pdf[25], expected, 0.02 * expected);
    double a2_v2 = 0, a2_v4 = 0;
    for (const auto& x : v) {
        const double c2 = dot<2>(x, x);
        a2_v2 += c2 / v.size();
        a2_v4 += c2 * c2 / v.size();
    }
    EXPECT_NEAR(sonine_a2_from_moments(2, a2_v2, a2_v4), 0.0, 0.02);
}
