// The wall-bounded continuum solver (Chebyshev across walls, Fourier along the channel):
// collocation operators against calculus, the wall conditions' invariants, and wall-bounded
// shear and heat modes of the nonlinear solver against the linear theory's rates.

#include "channel_options.hpp"
#include "granflow/continuum/time_integrator.hpp"
#include "granflow/continuum/wall_hydrodynamics.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/random.hpp"
#include "granflow/spectral/collocation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>

using namespace granflow;
using namespace granflow::continuum;
using granflow::continuum::test_setup::channel;
using spectral::CollocationAxis;

namespace {
constexpr double kPi = std::numbers::pi;

double derivative_error(const CollocationAxis& a, double k) {
    double worst = 0.0;
    for (int i = 0; i < a.n; ++i) {
        double d = 0.0;
        for (int j = 0; j < a.n; ++j)
            d += a.D[static_cast<std::size_t>(i * a.n + j)] *
                 std::sin(k * a.x[static_cast<std::size_t>(j)] + 0.3);
        worst =
            std::max(worst, std::abs(d - k * std::cos(k * a.x[static_cast<std::size_t>(i)] + 0.3)));
    }
    return worst;
}

// Integrates to tau_H = T (erk5, or an ImEx method), projecting the mass after every step.
void integrate(WallHydrodynamics& h, std::vector<double>& y, double T, double rtol = 1e-10,
               const std::string& method = "erk5") {
    IntegratorConfig c;
    c.method = parse_method(method);
    c.rtol = rtol;
    c.atol = 1e-14;
    const bool imex = is_imex(c.method);
    h.set_implicit_coefficients(y.data());
    TimeIntegrator integ(
        h.size(), c,
        [&](double, const double* s, double* f) { imex ? h.explicit_rhs(s, f) : h.rhs(s, f); },
        imex
            ? TimeIntegrator::Rhs([&](double, const double* s, double* f) { h.implicit_rhs(s, f); })
            : TimeIntegrator::Rhs{},
        imex ? TimeIntegrator::LinearSolve(
                   [&](double g, const double* b, double* x) { h.solve_implicit(g, b, x); })
             : TimeIntegrator::LinearSolve{});
    const double m0 = h.mass(y.data());
    integ.set_post_step([&](double, double* s) { h.project(s, m0); });
    integ.reset(0.0, y.data());
    integ.advance_to(T, y.data());
}

// Projection of field f on cos or sin (m pi x/L) across the channel (y-uniform fields).
double amplitude(const WallHydrodynamics& h, const std::vector<double>& y, std::size_t f, int m,
                 bool sine) {
    const auto& ax = h.axis(0);
    double s = 0.0, norm = 0.0;
    for (int i = 0; i < ax.n; ++i) {
        const double x = ax.x[static_cast<std::size_t>(i)];
        const double basis =
            sine ? std::sin(m * kPi * x / ax.length) : std::cos(m * kPi * x / ax.length);
        s += ax.weight[static_cast<std::size_t>(i)] * basis * h.field(y.data(), f)[i];
        norm += ax.weight[static_cast<std::size_t>(i)] * basis * basis;
    }
    return s / norm;
}

void set_profile(const WallHydrodynamics& h, std::vector<double>& y, std::size_t f, int m,
                 bool sine, double A) {
    const auto& ax = h.axis(0);
    const int ny = h.axis(1).n;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < ax.n; ++i) {
            const double x = ax.x[static_cast<std::size_t>(i)];
            h.field(y.data(), f)[i + ax.n * j] +=
                A * (sine ? std::sin(m * kPi * x / ax.length) : std::cos(m * kPi * x / ax.length));
        }
}
} // namespace

TEST(Collocation, ChebyshevAndFourierOperatorsAreSpectrallyAccurate) {
    const auto c16 = CollocationAxis::chebyshev(16, 10.0, 0.0);
    const auto c32 = CollocationAxis::chebyshev(32, 10.0, 0.0);
    EXPECT_EQ(c16.x.front(), 0.0);
    EXPECT_NEAR(c16.x.back(), 10.0, 1e-14);
    // A non-periodic function: the error falls faster than any power of N.
    const double e16 = derivative_error(c16, 1.3), e32 = derivative_error(c32, 1.3);
    std::printf("Chebyshev d/dx error: N=16 %.2e, N=32 %.2e\n", e16, e32);
    EXPECT_LT(e16, 1e-3);
    EXPECT_LT(e32, 1e-10);
    // Clenshaw-Curtis: the integral of sin(1.3 x + 0.3) over [0, 10].
    double q = 0.0;
    for (int j = 0; j < c32.n; ++j)
        q += c32.weight[static_cast<std::size_t>(j)] *
             std::sin(1.3 * c32.x[static_cast<std::size_t>(j)] + 0.3);
    EXPECT_NEAR(q, (std::cos(0.3) - std::cos(13.3)) / 1.3, 1e-12);
    // Fourier: exact for resolved modes; the filter keeps low modes, removes the Nyquist one.
    const auto f = CollocationAxis::fourier(16, 2 * kPi, 36.0);
    EXPECT_LT(derivative_error(f, 3.0), 1e-12);
    std::vector<double> low(16), nyq(16);
    for (int j = 0; j < 16; ++j) {
        low[static_cast<std::size_t>(j)] = std::cos(2.0 * f.x[static_cast<std::size_t>(j)]);
        nyq[static_cast<std::size_t>(j)] = (j % 2 == 0) ? 1.0 : -1.0;
    }
    double lo = 0.0, ny = 0.0;
    for (int i = 0; i < 16; ++i) {
        double a = 0.0, b = 0.0;
        for (int j = 0; j < 16; ++j) {
            a += f.filter[static_cast<std::size_t>(i * 16 + j)] * low[static_cast<std::size_t>(j)];
            b += f.filter[static_cast<std::size_t>(i * 16 + j)] * nyq[static_cast<std::size_t>(j)];
        }
        lo = std::max(lo, std::abs(a - low[static_cast<std::size_t>(i)]));
        ny = std::max(ny, std::abs(b));
    }
    EXPECT_LT(lo, 1e-12);
    EXPECT_LT(ny, 1e-12);
    // Interpolation between points.
    std::vector<double> v(static_cast<std::size_t>(c32.n));
    for (int j = 0; j < c32.n; ++j)
        v[static_cast<std::size_t>(j)] = std::exp(-c32.x[static_cast<std::size_t>(j)] / 3);
    EXPECT_NEAR(c32.interpolate(v, 4.321), std::exp(-4.321 / 3), 1e-12);
}

// The ImEx stage solve inverts I - gamma L exactly (to round-off) for every kind of wall,
// including fixed values, Neumann-type rows and the jump's Robin rows.
TEST(WallContinuum, ImplicitSolveInvertsTheImplicitOperator) {
    for (int kind = 0; kind < 4; ++kind) {
        auto o = channel(0.9, kind == 1 || kind == 3 ? 1.0 : 0.0);
        o.grid = {16, 16};
        if (kind >= 2) {
            o.walls.kind = "box";
            o.walls.axes = {true, true, false};
            o.walls.temperature = {kind == 3 ? 1.0 : 0.0, 0.0, 0.0, kind == 3 ? 2.0 : 0.0, 0, 0};
        }
        if (kind == 1) o.walls.temperature_jump = true;
        WallHydrodynamics h(o);
        auto y = h.rest_state();
        for (std::size_t q = 0; q < 4 * h.points(); ++q) y[q] += 0.1 * std::sin(0.37 * q * q + 1.0);
        h.impose_walls(y.data());
        h.set_implicit_coefficients(y.data());
        std::vector<double> Ly(h.size()), r(h.size()), x(h.size());
        h.implicit_rhs(y.data(), Ly.data());
        const double gamma = 50.0;
        for (std::size_t q = 0; q < y.size(); ++q) r[q] = y[q] - gamma * Ly[q];
        h.solve_implicit(gamma, r.data(), x.data());
        double worst = 0.0;
        for (std::size_t q = 0; q < y.size(); ++q) worst = std::max(worst, std::abs(x[q] - y[q]));
        EXPECT_LT(worst, 1e-10) << "wall kind " << kind;
    }
}

// The rest state of elastic walls is a fixed point; thermal walls at T_w fix b = ln T_w.
TEST(WallContinuum, RestStatesAreFixedPoints) {
    for (double tw : {0.0, 1.0}) {
        WallHydrodynamics h(channel(1.0, tw));
        EXPECT_EQ(h.hcs_scaling(), tw == 0.0);
        auto y = h.rest_state();
        std::vector<double> f(h.size());
        h.rhs(y.data(), f.data());
        double worst = 0.0;
        for (std::size_t i = 0; i < 4 * h.points(); ++i) worst = std::max(worst, std::abs(f[i]));
        EXPECT_LT(worst, 1e-12) << "T_w = " << tw;
        EXPECT_NEAR(h.mass(y.data()), 1.0, 1e-13);
    }
}

// Specular walls at alpha = 1: from a perturbed state (all fields, across and along the
// channel) the energy and the tangential momentum are kept, the mass exactly (projection);
// the wall-normal velocity stays zero at the walls.
TEST(WallContinuum, SpecularWallsKeepEnergyAndTangentialMomentum) {
    auto o = channel(1.0, 0.0);
    o.grid = {16, 16};
    WallHydrodynamics h(o);
    auto y = h.rest_state();
    set_profile(h, y, 0, 1, false, 0.05);
    set_profile(h, y, 2, 2, false, 0.05);
    set_profile(h, y, 3, 3, false, 0.05);
    set_profile(h, y, 1, 1, true, 0.05);
    // a y-dependent shear too
    const auto& ay = h.axis(1);
    for (int j = 0; j < ay.n; ++j)
        for (int i = 0; i < h.axis(0).n; ++i)
            h.field(y.data(), 2)[i + h.axis(0).n * j] +=
                0.03 * std::sin(2 * kPi * ay.x[static_cast<std::size_t>(j)] / ay.length);
    h.impose_walls(y.data());
    double th0, fl0;
    h.energy(y.data(), th0, fl0);
    const auto p0 = h.momentum(y.data());
    const double m0 = h.mass(y.data());
    integrate(h, y, 20.0);
    double th, fl;
    h.energy(y.data(), th, fl);
    const auto p = h.momentum(y.data());
    std::printf("specular alpha=1: E/E0 - 1 = %.2e, flow share %.3f -> %.3f, p_y %.3e -> %.3e\n",
                (th + fl) / (th0 + fl0) - 1, fl0 / (th0 + fl0), fl / (th + fl), p0[1], p[1]);
    EXPECT_NEAR((th + fl) / (th0 + fl0), 1.0, 1e-7);
    EXPECT_LT(fl, 0.9 * fl0); // viscosity turned flow into heat meanwhile
    EXPECT_NEAR(p[1], p0[1], 1e-8);
    EXPECT_NEAR(h.mass(y.data()), m0, 1e-14);
    EXPECT_EQ(h.dissipated(y.data()), 0.0);
    EXPECT_EQ(h.wall_heat(y.data()), 0.0);
    for (int j = 0; j < ay.n; ++j) {
        EXPECT_EQ(h.field(y.data(), 1)[0 + h.axis(0).n * j], 0.0);
        EXPECT_EQ(h.field(y.data(), 1)[h.axis(0).n - 1 + h.axis(0).n * j], 0.0);
    }
}

// Inelastic (alpha = 0.9, HCS-scaled) between specular walls the physical tangential momentum
// is still kept (the scaled one grows as exp(zeta* tau_H/2)); in a closed specular box at
// alpha = 1 the energy is kept and both velocity components vanish at their walls.
TEST(WallContinuum, InelasticChannelAndClosedBoxKeepTheirInvariants) {
    {
        auto o = channel(0.9, 0.0);
        o.grid = {16, 16};
        WallHydrodynamics h(o);
        auto y = h.rest_state();
        set_profile(h, y, 2, 2, false, 0.05);
        set_profile(h, y, 3, 1, false, 0.05);
        const auto& ay = h.axis(1);
        for (int j = 0; j < ay.n; ++j)
            for (int i = 0; i < h.axis(0).n; ++i)
                h.field(y.data(), 2)[i + h.axis(0).n * j] +=
                    0.05 + 0.03 * std::cos(2 * kPi * ay.x[static_cast<std::size_t>(j)] / ay.length);
        const double p0 = h.momentum(y.data())[1];
        const double T = 30.0;
        integrate(h, y, T, 1e-10, "imex4");
        const double p = h.momentum(y.data())[1] * std::exp(-0.5 * h.zeta_star() * T);
        std::printf("specular alpha=0.9: physical p_y %.9f -> %.9f\n", p0, p);
        EXPECT_NEAR(p / p0, 1.0, 1e-7);
    }
    {
        WallHydroOptions o = channel(1.0, 0.0);
        o.walls.kind = "box";
        o.walls.axes = {true, true, false};
        o.grid = {16, 16};
        WallHydrodynamics h(o);
        EXPECT_TRUE(h.axis(1).walls());
        auto y = h.rest_state();
        const auto& ax = h.axis(0);
        const auto& ay = h.axis(1);
        for (int j = 0; j < ay.n; ++j)
            for (int i = 0; i < ax.n; ++i) {
                const double X = ax.x[static_cast<std::size_t>(i)] / ax.length;
                const double Y = ay.x[static_cast<std::size_t>(j)] / ay.length;
                const int p = i + ax.n * j;
                h.field(y.data(), 0)[p] += 0.05 * std::cos(kPi * X) * std::cos(2 * kPi * Y);
                h.field(y.data(), 1)[p] += 0.05 * std::sin(kPi * X) * std::cos(kPi * Y);
                h.field(y.data(), 2)[p] += 0.05 * std::cos(kPi * X) * std::sin(2 * kPi * Y);
                h.field(y.data(), 3)[p] += 0.05 * std::cos(2 * kPi * X) * std::cos(kPi * Y);
            }
        h.impose_walls(y.data());
        double th0, fl0;
        h.energy(y.data(), th0, fl0);
        const double m0 = h.mass(y.data());
        integrate(h, y, 20.0, 1e-10, "imex4");
        double th, fl;
        h.energy(y.data(), th, fl);
        std::printf("specular box alpha=1: E/E0 - 1 = %.2e\n", (th + fl) / (th0 + fl0) - 1);
        EXPECT_NEAR((th + fl) / (th0 + fl0), 1.0, 1e-7);
        EXPECT_NEAR(h.mass(y.data()), m0, 1e-14);
        for (int t = 0; t < 17; ++t) {
            EXPECT_EQ(h.field(y.data(), 1)[0 + ax.n * t], 0.0);          // ux at x = 0
            EXPECT_EQ(h.field(y.data(), 2)[t + ax.n * (ay.n - 1)], 0.0); // uy at y = L
        }
    }
}

// Thermal walls at alpha = 1 and T_w = 2 heat a gas at T0 = 1 to T_w; what they gave is the
// energy gained (E - Q = E0), and no-slip walls take the flow's momentum.
// The filter's energy between walls (filter_energy): the booked rate is the change the filter
// makes to the quadrature energy, measured by central differences along the filtered and the
// unfiltered tendencies of a rough channel state.
TEST(WallContinuum, FilterEnergyIsTheFiltersChangeOfTheEnergy) {
    auto o = channel(0.9, 1.0);
    o.grid = {16, 8};
    auto plain_o = o;
    plain_o.filter_order = 0.0;
    const WallHydrodynamics h(o), plain(plain_o);
    auto y = h.rest_state();
    Random rng(3);
    for (std::size_t f = 0; f < 4; ++f)
        for (std::size_t p = 0; p < h.points(); ++p)
            h.field(y.data(), f)[p] += 0.3 * (2.0 * rng.uniform() - 1.0);
    h.impose_walls(y.data());
    std::vector<double> with(h.size()), without(h.size());
    h.rhs(y.data(), with.data());
    plain.rhs(y.data(), without.data());
    auto rate = [&](const std::vector<double>& v) {
        const double t = 1e-5;
        double e[2];
        for (int s = 0; s < 2; ++s) {
            auto z = y;
            for (std::size_t q = 0; q < 4 * h.points(); ++q) z[q] += (s ? -t : t) * v[q];
            double thermal, flow;
            h.energy(z.data(), thermal, flow);
            e[s] = thermal + flow;
        }
        return (e[0] - e[1]) / (2 * t);
    };
    const double change = rate(with) - rate(without);
    const double booked = -with[4 * h.points() + 3]; // filter_energy is 0 in y
    EXPECT_GT(std::abs(change), 1e-3 * std::abs(rate(without)));
    EXPECT_NEAR(booked, change, 1e-6 * std::abs(change));
    EXPECT_EQ(without[4 * h.points() + 3], 0.0); // no filter, nothing booked
}

TEST(WallContinuum, ThermalWallsRelaxTheGasToTheirTemperature) {
    auto o = channel(1.0, 2.0);
    o.grid = {16, 4};
    o.L = 30.0;
    WallHydrodynamics h(o);
    auto y = h.rest_state();
    // rest_state has b = ln 2 everywhere; start from T0 = 1 inside instead.
    for (int j = 0; j < h.axis(1).n; ++j)
        for (int i = 1; i + 1 < h.axis(0).n; ++i) {
            const double x = h.axis(0).x[static_cast<std::size_t>(i)] / h.axis(0).length;
            h.field(y.data(), 3)[i + h.axis(0).n * j] =
                std::log(2.0) * (1 - std::pow(std::sin(kPi * x), 2));
        }
    double th0, fl0;
    h.energy(y.data(), th0, fl0);
    integrate(h, y, 800.0, 1e-8, "imex4");
    double th, fl;
    h.energy(y.data(), th, fl);
    double worst = 0.0;
    for (std::size_t p = 0; p < h.points(); ++p)
        worst = std::max(worst, std::abs(std::exp(h.field(y.data(), 3)[p]) - 2.0));
    std::printf("thermal T_w = 2: max |T - T_w| = %.2e, (E - Q)/E0 - 1 = %.2e\n", worst,
                (th + fl - h.wall_heat(y.data())) / (th0 + fl0) - 1);
    EXPECT_LT(worst, 1e-3);
    EXPECT_NEAR((th + fl - h.wall_heat(y.data())) / (th0 + fl0), 1.0, 1e-6);
    EXPECT_NEAR(th + fl, 2.0, 2e-3); // E/N = (d/2) T_w with d = 2
}

// Wall-bounded modes of the nonlinear solver against the linear theory (independent code):
// between specular walls cos(m pi x/L) modes of the shear and heat kind are exact
// eigenmodes at k = m pi/L (HCS-scaled, alpha = 0.9: the m = 1 shear mode grows, m = 8 decays);
// between no-slip thermal walls at alpha = 1 the shear mode sin(m pi x/L) decays at -nu k^2.
TEST(WallContinuum, WallBoundedModesFollowTheLinearTheory) {
    const double L = 60.0;
    {
        WallHydrodynamics h(channel(0.9, 0.0));
        const LinearTheory lt(channel(0.9, 0.0).model, 0.25);
        for (const std::string method : {"erk5", "imex4"})
            for (int m : {1, 8}) {
                auto y = h.rest_state();
                set_profile(h, y, 2, m, false, 1e-6);
                const double a0 = amplitude(h, y, 2, m, false);
                const double T = 10.0;
                integrate(h, y, T, 1e-10, method);
                const double rate = std::log(amplitude(h, y, 2, m, false) / a0) / T;
                const double theory = lt.shear_rate(m * kPi / L);
                std::printf("specular shear m=%d (%s): %.6f vs linear theory %.6f\n", m,
                            method.c_str(), rate, theory);
                EXPECT_NEAR(rate / theory, 1.0, 1e-3);
            }
        for (int m : {1, 2}) {
            const double k = m * kPi / L;
            for (const auto& mode : lt.longitudinal_modes(k)) {
                if (std::abs(mode.rate.imag()) > 1e-12) continue; // the heat mode is real
                // e^{ikx} and its mirror e^{-ikx} (u_par odd): a = c0 cos, u_x = i c1 sin, b = cos.
                const auto c0 = mode.vector[0] / mode.vector[2];
                const auto c1 = mode.vector[1] / mode.vector[2];
                auto y = h.rest_state();
                const double A = 1e-6;
                set_profile(h, y, 0, m, false, A * c0.real());
                set_profile(h, y, 1, m, true, A * (std::complex<double>(0, 1) * c1).real());
                set_profile(h, y, 3, m, false, A);
                h.impose_walls(y.data());
                const double T = 10.0;
                integrate(h, y, T);
                const double rate = std::log(amplitude(h, y, 3, m, false) / A) / T;
                std::printf("specular heat m=%d: %.6f vs linear theory %.6f\n", m, rate,
                            mode.rate.real());
                EXPECT_NEAR(rate, mode.rate.real(), 1e-3 * std::abs(mode.rate.real()));
            }
        }
    }
    {
        // At alpha = 1 there is no cooling: the shear mode decays at -nu k^2 with the elastic
        // Enskog nu = eta/(n omega) per collision time (sigma = m = T0 = 1).
        const auto o = channel(1.0, 1.0);
        WallHydrodynamics h(o);
        const double n0 = physics::number_density(2, 0.25);
        const double nu =
            o.model.transport(n0, 1.0).eta / (n0 * o.model.collision_frequency(n0, 1.0));
        for (int m : {1, 2}) {
            auto y = h.rest_state();
            set_profile(h, y, 2, m, true, 1e-6);
            h.impose_walls(y.data());
            const double T = 20.0;
            integrate(h, y, T, 1e-10, m == 1 ? "erk5" : "imex4");
            const double rate = std::log(amplitude(h, y, 2, m, true) / 1e-6) / T;
            const double theory = -nu * std::pow(m * kPi / L, 2);
            std::printf("no-slip shear m=%d: %.6f vs linear theory %.6f\n", m, rate, theory);
            EXPECT_NEAR(rate / theory, 1.0, 1e-3);
        }
    }
}
