// Frame analysis on synthetic fields with known answers: correlations against a direct
// real-space sum, G(r) against S(k) (Parseval), the vortex diameter of a shear wave against
// its Bessel-function form, the shear indicator.

#include "granflow/analysis/frame_analysis.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace granflow::analysis;
constexpr double pi = std::numbers::pi;

namespace {
// Smooth random fields: a few low Fourier modes of random amplitude on top of a uniform gas.
GridFields random_fields(int M, double L, int modes, unsigned seed) {
    GridFields f;
    f.d = 2;
    f.M = M;
    f.L = L;
    const std::size_t np = static_cast<std::size_t>(M) * M;
    f.n.assign(np, 0.5);
    f.g.assign(2 * np, 0.0);
    f.energy.assign(np, 0.0);
    granflow::Random rng(seed);
    for (int m = 0; m < modes; ++m) {
        const int kx = static_cast<int>(rng.below(4)), ky = static_cast<int>(rng.below(4)) - 2;
        const double ph = 2 * pi * rng.uniform(), an = 0.05 * rng.normal(), ax = 0.1 * rng.normal(),
                     ay = 0.1 * rng.normal(), ae = 0.05 * rng.normal();
        for (int y = 0; y < M; ++y)
            for (int x = 0; x < M; ++x) {
                const double c = std::cos(2 * pi * (kx * x + ky * y) / M + ph);
                const auto p = static_cast<std::size_t>(y * M + x);
                f.n[p] += an * c;
                f.g[2 * p] += ax * c;
                f.g[2 * p + 1] += ay * c;
                f.energy[p] += ae * c;
            }
    }
    for (std::size_t p = 0; p < np; ++p) f.energy[p] += 1.0 * f.n[p]; // T about 1
    return f;
}
} // namespace

TEST(FrameAnalysis, CorrelationsMatchADirectRealSpaceSum) {
    const int M = 16;
    const double L = 32.0, h = L / M, dr = 1.5, T = 0.7;
    const auto f = random_fields(M, L, 6, 3);
    const auto c = correlations(f, T, dr);
    const std::size_t np = static_cast<std::size_t>(M) * M;
    double nm = 0, em = 0;
    for (std::size_t p = 0; p < np; ++p) {
        nm += f.n[p] / np;
        em += f.energy[p];
    }
    const double e_per = em / (nm * np);
    std::vector<double> nn(c.r.size(), 0), ee(c.r.size(), 0), par(c.r.size(), 0),
        perp(c.r.size(), 0), cnt(c.r.size(), 0);
    for (int jy = -M / 2 + 1; jy <= M / 2; ++jy)
        for (int jx = -M / 2 + 1; jx <= M / 2; ++jx) {
            const double rx = jx * h, ry = jy * h, rr = std::hypot(rx, ry);
            const auto b = static_cast<std::size_t>(rr / dr);
            if (b >= c.r.size()) continue;
            double cnn = 0, cee = 0, cxx = 0, cxy = 0, cyy = 0;
            for (int y = 0; y < M; ++y)
                for (int x = 0; x < M; ++x) {
                    const auto p = static_cast<std::size_t>(y * M + x);
                    const auto q =
                        static_cast<std::size_t>(((y + jy + M) % M) * M + (x + jx + M) % M);
                    cnn += (f.n[q] - nm) * (f.n[p] - nm);
                    cee += (f.energy[q] - f.n[q] * e_per) * (f.energy[p] - f.n[p] * e_per);
                    cxx += f.g[2 * q] * f.g[2 * p];
                    cyy += f.g[2 * q + 1] * f.g[2 * p + 1];
                    cxy += f.g[2 * q] * f.g[2 * p + 1];
                }
            cnn /= np;
            cee /= np;
            cxx /= np;
            cxy /= np;
            cyy /= np;
            const double along =
                rr > 0 ? (rx * rx * cxx + 2 * rx * ry * cxy + ry * ry * cyy) / (rr * rr)
                       : 0.5 * (cxx + cyy);
            nn[b] += cnn;
            ee[b] += cee;
            par[b] += along;
            perp[b] += cxx + cyy - along;
            cnt[b] += 1;
        }
    for (std::size_t b = 0; b < c.r.size(); ++b) {
        ASSERT_EQ(static_cast<double>(c.counts[b]), cnt[b]);
        if (cnt[b] == 0) continue;
        const double w = 1 / (cnt[b] * nm * nm);
        EXPECT_NEAR(c.nn[b], nn[b] * w, 1e-13) << b;
        EXPECT_NEAR(c.ee[b], ee[b] * w / (T * T), 1e-12) << b;
        EXPECT_NEAR(c.par[b], par[b] * w / T, 1e-12) << b;
        EXPECT_NEAR(c.perp[b], perp[b] * w / T, 1e-12) << b;
    }
}

// G_nn(0) = sum_k S_nn(k)/N: the r = 0 bin (dr below the cell) against the shell sums of a
// field whose modes all lie inside the shells.
TEST(FrameAnalysis, CorrelationAtZeroIsTheSumOfTheStructureFactor) {
    const int M = 32;
    const double L = 40.0;
    const auto f = random_fields(M, L, 8, 7);
    const auto c = correlations(f, 1.0, 0.5 * L / M);
    const auto s = structure_factors(f, 1.0);
    double N = 0, sum = 0;
    for (double x : f.n) N += x * (L / M) * (L / M);
    for (std::size_t b = 0; b < s.k.size(); ++b) sum += s.modes[b] * s.nn[b];
    EXPECT_NEAR(c.nn[0], sum / N, 1e-12 * c.nn[0]);
}

// A transverse wave g_y = B cos(2 pi m x/L) in a uniform gas: G_perp(r, theta) = (B^2/2)
// cos^2(theta) cos(k r cos theta), whose angle average is (B^2/2)[J0(kr) - J1(kr)/(kr)], with
// its first minimum at kr = 3.51832 (a root of J1 + J0/x - 2 J1/x^2); with m = 2 that is
// r = 0.28000 L. m = 1 is the box's shear mode (indicator 1), m = 2 carries none of it.
TEST(FrameAnalysis, ShearWaveGivesTheBesselMinimumAndTheShearIndicator) {
    for (int m : {1, 2}) {
        GridFields f;
        f.d = 2;
        f.M = 256;
        f.L = 200.0;
        const std::size_t np = 256u * 256u;
        f.n.assign(np, 0.3);
        f.g.assign(2 * np, 0.0);
        f.energy.assign(np, 0.0);
        for (int y = 0; y < f.M; ++y)
            for (int x = 0; x < f.M; ++x) {
                const auto p = static_cast<std::size_t>(y * f.M + x);
                const double gy = 0.05 * std::cos(2 * pi * m * x / f.M);
                f.g[2 * p + 1] = gy;
                f.energy[p] = 0.3 * 1.0 + 0.5 * gy * gy / 0.3; // T = 1 plus the flow
            }
        AnalysisOptions o;
        o.dr = 2.0;
        const auto a = analyse_frame(f, o);
        EXPECT_NEAR(a.temperature, 1.0, 1e-10);      // sums over 65536 cells
        EXPECT_NEAR(a.density_contrast, 0.0, 1e-10); // round-off of the mean
        if (m == 1) {
            EXPECT_NEAR(a.shear_fraction, 1.0, 1e-12);
        } else {
            EXPECT_NEAR(a.shear_fraction, 0.0, 1e-12);
            const double expected = 3.5183244 / (2 * pi * m) * f.L;
            // The binned minimum converges with the grid: 1.1% low at 128^2, 0.2% at 256^2,
            // 0.04% at 512^2 (dr = 2).
            EXPECT_NEAR(a.xi / expected, 1.0, 0.005) << a.xi << " vs " << expected;
        }
    }
}

TEST(FrameAnalysis, DensityPdfAndDenseMassFraction) {
    GridFields f;
    f.d = 2;
    f.M = 8;
    f.L = 8.0;
    f.n.assign(64, 1.0);
    for (std::size_t p = 0; p < 16; ++p) f.n[p] = 4.0; // a quarter of the cells at 4x
    f.g.assign(128, 0.0);
    f.energy = f.n;
    const double mean = (16 * 4.0 + 48 * 1.0) / 64;
    const auto a = analyse_frame(f, AnalysisOptions{});
    EXPECT_NEAR(a.dense_mass_fraction, 16 * 4.0 / (16 * 4.0 + 48), 1e-14);
    double area = 0;
    for (std::size_t b = 0; b < a.pdf.size(); ++b)
        area += a.pdf[b] * (a.pdf_edges[b + 1] - a.pdf_edges[b]);
    EXPECT_NEAR(area, 1.0, 1e-12);
    const double var = (16 * 16.0 + 48 * 1.0) / 64 - mean * mean;
    EXPECT_NEAR(a.density_contrast, std::sqrt(var) / mean, 1e-12);
}

// The collision-clock ratio: 1 for a uniform gas; for half the cells at density n1 and half
// at n2 (same T) it is [n1 omega(n1) + n2 omega(n2)] / [2 <n> omega(<n>)].
TEST(FrameAnalysis, ClockRatioOfUniformAndTwoDensityFields) {
    GridFields f;
    f.d = 2;
    f.M = 8;
    f.L = 16.0;
    f.g.assign(128, 0.0);
    f.n.assign(64, 0.3);
    f.energy.assign(64, 0.3 * 1.5); // T = 1.5
    EXPECT_NEAR(analyse_frame(f, AnalysisOptions{}).clock_ratio, 1.0, 1e-12);
    for (std::size_t p = 0; p < 64; ++p) {
        f.n[p] = p < 32 ? 0.1 : 0.5;
        f.energy[p] = f.n[p] * 1.5;
    }
    using granflow::physics::collision_frequency;
    const double expected =
        (0.1 * collision_frequency(2, 0.1, 1.5) + 0.5 * collision_frequency(2, 0.5, 1.5)) /
        (2 * 0.3 * collision_frequency(2, 0.3, 1.5));
    EXPECT_NEAR(analyse_frame(f, AnalysisOptions{}).clock_ratio, expected, 1e-12);
}

// The vortex size on synthetic G_perp(r) = 0.1 exp(-r/5) - depth exp(-(r - 40.3)^2/200) with
// 2-sigma bins and 1-sigma cells (G(0) = 0.1 - depth, noise unit G(0)/sqrt(cells)): a clean
// dip gives its centre with a small error; scatter on the bins widens the error so that it
// covers the centre; a dip of two noise units gives no xi but is reported as the deepest
// minimum with its significance, and a G_perp without a negative minimum gives neither.
TEST(FrameAnalysis, VortexSizeCarriesAnErrorAndSaysWhenItIsNotSignificant) {
    auto make = [](double depth, double scatter, std::uint64_t seed) {
        Correlations c;
        c.spacing = 1.0;
        c.cells = 256.0 * 256.0;
        granflow::Random rng(seed);
        for (int b = 0; b < 64; ++b) {
            const double r = 2.0 * b;
            c.r.push_back(r);
            c.counts.push_back(1);
            c.perp.push_back(0.1 * std::exp(-r / 5.0) -
                             depth * std::exp(-(r - 40.3) * (r - 40.3) / 200.0) +
                             (b > 0 ? scatter * (2.0 * rng.uniform() - 1.0) : 0.0));
        }
        return c;
    };
    const double unit = 0.1 / 256.0; // G(0)/sqrt(cells) for small depths
    const auto clean = vortex_size(make(0.01, 0.0, 1));
    EXPECT_NEAR(clean.xi, 40.3, 0.3);
    EXPECT_LT(clean.error, 0.3);
    EXPECT_GT(clean.significance, 3.0);
    EXPECT_DOUBLE_EQ(clean.deepest, clean.xi);

    // Scatter of a tenth of the dip on every bin: 20 draws, each with a wider error than the
    // clean dip's (measured 0.27-4.9 against 0.02), and 3 errors cover the centre in all 20.
    int covered = 0;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
        const auto noisy = vortex_size(make(0.01, 0.001, seed));
        ASSERT_TRUE(std::isfinite(noisy.xi)) << seed;
        EXPECT_GT(noisy.error, clean.error) << seed;
        covered += std::abs(noisy.xi - 40.3) < 3.0 * noisy.error;
    }
    EXPECT_GE(covered, 18);

    const auto shallow = vortex_size(make(2.0 * unit, 0.0, 1));
    EXPECT_TRUE(std::isnan(shallow.xi));
    EXPECT_TRUE(std::isnan(shallow.error));
    EXPECT_NEAR(shallow.deepest, 40.3, 1.0);
    EXPECT_NEAR(shallow.significance, 2.0, 0.1);

    const auto none = vortex_size(make(0.0, 0.0, 1));
    EXPECT_TRUE(std::isnan(none.xi));
    EXPECT_TRUE(std::isnan(none.deepest));
    EXPECT_EQ(none.significance, 0.0);
}
