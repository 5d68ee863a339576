// Spectral derivatives of smooth periodic fields to 1e-12, and products free of aliasing.

#include "granflow/spectral/grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace granflow::spectral;
constexpr double pi = std::numbers::pi;

namespace {
template <class F>
RealField sample(const PeriodicGrid& g, F f) {
    RealField r = g.real_field();
    const int n = g.points_per_side();
    const double h = g.spacing();
    const int nz = g.dimension() == 3 ? n : 1;
    for (int z = 0; z < nz; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x)
                r[(static_cast<std::size_t>(z) * n + y) * n + x] = f(x * h, y * h, z * h);
    return r;
}
double max_error(const RealField& a, const RealField& b) {
    double e = 0;
    for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, std::abs(a[i] - b[i]));
    return e;
}
} // namespace

TEST(Spectral, RoundTripAndDerivativesOfSmoothFields2D) {
    const double L = 7.0;
    const PeriodicGrid g(2, 64, L);
    const double k = 2 * pi / L;
    // exp(sin) is not band-limited, but its spectrum falls off faster than any power.
    auto f = [k](double x, double y, double) {
        return std::exp(std::sin(k * x)) * std::cos(2 * k * y) + std::sin(3 * k * y);
    };
    auto fx = [k](double x, double y, double) {
        return k * std::cos(k * x) * std::exp(std::sin(k * x)) * std::cos(2 * k * y);
    };
    auto fy = [k](double x, double y, double) {
        return -2 * k * std::exp(std::sin(k * x)) * std::sin(2 * k * y) +
               3 * k * std::cos(3 * k * y);
    };
    const auto r = sample(g, f);
    SpectralField s, d;
    RealField back;
    g.fft().forward(r, s);
    g.fft().backward(s, back);
    EXPECT_LT(max_error(back, r), 1e-14);
    g.derivative(s, 0, d);
    g.fft().backward(d, back);
    EXPECT_LT(max_error(back, sample(g, fx)), 1e-12);
    g.derivative(s, 1, d);
    g.fft().backward(d, back);
    EXPECT_LT(max_error(back, sample(g, fy)), 1e-12);
}

TEST(Spectral, DerivativesIn3D) {
    const double L = 5.0;
    const PeriodicGrid g(3, 32, L);
    const double k = 2 * pi / L;
    const auto r = sample(g, [k](double x, double y, double z) {
        return std::sin(k * x + 2 * k * y) * std::cos(3 * k * z);
    });
    const auto dz = sample(g, [k](double x, double y, double z) {
        return -3 * k * std::sin(k * x + 2 * k * y) * std::sin(3 * k * z);
    });
    SpectralField s, d;
    RealField back;
    g.fft().forward(r, s);
    g.derivative(s, 2, d);
    g.fft().backward(d, back);
    EXPECT_LT(max_error(back, dz), 1e-12);
}

TEST(Spectral, QuadraticProductsAreFreeOfAliasing) {
    // cos(a x) cos(b x) = [cos((a+b)x) + cos((a-b)x)]/2 with a + b beyond the grid's n/2:
    // the resolved part cos((a-b)x)/2 must come out exactly, with nothing aliased into mode
    // n - (a+b), which the naive product on the n grid fills.
    const int n = 32;
    const double L = 2 * pi;
    const PeriodicGrid g(2, n, L);
    const int a = 13, b = 11; // a + b = 24 > 16, alias at 32 - 24 = 8
    const auto fa = sample(g, [](double x, double, double) { return std::cos(13 * x); });
    const auto fb = sample(g, [](double x, double, double) { return std::cos(11 * x); });
    SpectralField sa, sb, prod;
    g.fft().forward(fa, sa);
    g.fft().forward(fb, sb);
    g.dealiased_product(sa, sb, prod);
    RealField back;
    g.fft().backward(prod, back);
    const auto expected = sample(g, [](double x, double, double) { return 0.5 * std::cos(2 * x); });
    EXPECT_LT(max_error(back, expected), 1e-13);
    // The naive product does alias into mode 8.
    RealField naive = g.real_field();
    for (std::size_t i = 0; i < naive.size(); ++i) naive[i] = fa[i] * fb[i];
    SpectralField sn;
    g.fft().forward(naive, sn);
    EXPECT_GT(std::abs(sn[n - a - b]) / (n * n), 0.2);
    EXPECT_LT(std::abs(prod[n - a - b]) / (n * n), 1e-14);
}

// Compact derivatives (fluctuating runs) are the corner differences: for every pair of axes,
// D_j G_l f, with G_l from the cells to their corners (offset h/2 on every axis) and D_j = -G_j^T
// back to the cells, written here as stencils, equals the compact spectral derivative along l
// then j of a random field, apart from the Nyquist modes, which spectral derivatives leave out.
TEST(Spectral, CompactDerivativesAreTheCornerDifferences) {
    for (int d : {2, 3}) {
        const int n = d == 2 ? 16 : 8;
        PeriodicGrid g(d, n, 11.0);
        g.use_compact_derivatives();
        const std::size_t np = g.real_size(), nc = std::size_t{1} << d;
        const auto un = static_cast<std::size_t>(n);
        auto shifted = [&](std::size_t p, std::size_t o, int dir) { // p + dir o, periodic
            const std::size_t at[3] = {p % un, (p / un) % un, p / (un * un)};
            std::size_t q = 0, stride = 1;
            for (int a = 0; a < d; ++a, stride *= un)
                q += ((at[a] + un + static_cast<std::size_t>(dir) * ((o >> a) & 1)) % un) * stride;
            return q;
        };
        RealField f(np);
        std::uint64_t state = 12345;
        for (double& v : f) { // a reproducible field of uniform values in [-1, 1)
            state = state * 6364136223846793005ull + 1442695040888963407ull;
            v = static_cast<double>(state >> 11) / 4503599627370496.0 - 1.0;
        }
        const double c = 1.0 / std::ldexp(g.spacing(), d - 1);
        for (int l = 0; l < d; ++l)
            for (int j = 0; j < d; ++j) {
                RealField corner(np, 0.0), stencil(np, 0.0);
                for (std::size_t p = 0; p < np; ++p) // corner p: cells p + o
                    for (std::size_t o = 0; o < nc; ++o)
                        corner[p] += c * (((o >> l) & 1) ? 1.0 : -1.0) * f[shifted(p, o, 1)];
                for (std::size_t p = 0; p < np; ++p) // cell p: corners p - o
                    for (std::size_t o = 0; o < nc; ++o)
                        stencil[p] -= c * (((o >> j) & 1) ? 1.0 : -1.0) * corner[shifted(p, o, -1)];
                SpectralField s, dl, djl;
                g.fft().forward(stencil, s);
                for (std::size_t m = 0; m < s.size(); ++m)
                    if (g.nyquist(m)) s[m] = 0.0;
                g.fft().backward(s, stencil);
                g.fft().forward(f, s);
                g.derivative(s, l, dl);
                g.derivative(dl, j, djl);
                RealField spectral;
                g.fft().backward(djl, spectral);
                EXPECT_LT(max_error(stencil, spectral), 1e-12)
                    << "d = " << d << ", D_" << j << " G_" << l;
            }
    }
}
