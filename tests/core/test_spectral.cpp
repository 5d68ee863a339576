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
