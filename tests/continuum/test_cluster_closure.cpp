// The cluster closure of the periodic continuum (local_terms.hpp, docs/physics.md section 4):
// the packed-phase pressure against its formula, zero below its onset and booked as stored
// work; the shock viscosity acting only where the flow compresses (a shear wave, whose
// divergence vanishes, and the HCS are untouched); the step limits of a state.

#include "periodic_options.hpp"

#include "granflow/continuum/config.hpp"
#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/local_terms.hpp"
#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

using namespace granflow;
using namespace granflow::continuum;

namespace {

HydroOptions options(double shock, double packing) {
    HydroOptions o = test_setup::periodic_box();
    o.shock_viscosity = shock;
    o.packing_pressure = packing;
    return o;
}

// One block of uniform points (no gradients but d_x u_x = div) at the volume fractions phi,
// temperature theta = 1, at rest.
struct Block {
    static constexpr std::size_t n = 5;
    std::vector<std::array<double, n>> arrays = std::vector<std::array<double, n>>(40);
    LocalBlock<2> blk{};
    Block(const std::array<double, n>& phi, double phi0, double div) {
        std::size_t next = 0;
        auto take = [&] { return arrays[next++].data(); };
        for (std::size_t f = 0; f < 4; ++f) {
            double* v = take();
            for (std::size_t i = 0; i < n; ++i) v[i] = f == 0 ? std::log(phi[i] / phi0) : 0.0;
            blk.in[f] = v;
            for (std::size_t j = 0; j < 2; ++j) {
                double* g = take();
                std::fill(g, g + n, (f == 1 && j == 0) ? div : 0.0);
                blk.grad[f][j] = g;
            }
            blk.out[f] = take();
        }
        for (auto& F : blk.F) F = take();
        for (auto& G : blk.G) G = take();
        for (auto& s : blk.scratch) s = take();
        blk.packing_work = take();
    }
};

} // namespace

TEST(ClusterClosure, PackedPressureFollowsItsFormulaAboveTheOnsetOnly) {
    const auto o = options(0.0, 10.0);
    const auto u = reduced_units(o.model, o.phi0, true);
    auto k = local_constants(o, u, 1.0);
    const double onset = physics::torquato_close_packing(2);
    const double limit = physics::crystalline_close_packing(2);
    EXPECT_NEAR(limit, 0.9068996821, 1e-9);
    k.packing_onset = onset;
    k.packing_span = limit - onset;
    k.packing_k = 10.0 * 1.7; // K T_g/T_H with T_g = 1.7 T_H
    const std::array<double, Block::n> phi{0.25, 0.5, onset, 0.86, limit};
    const double div = -0.3;
    Block b(phi, o.phi0, div);
    double clock = 0, loss = 0;
    ASSERT_TRUE((local_terms<2>(k, b.blk, Block::n, clock, loss)));
    for (std::size_t i = 0; i < Block::n; ++i) {
        const double rho = phi[i] / o.phi0;
        const double x = std::max(0.0, phi[i] - onset) / (limit - onset);
        const double ps = 17.0 * x * x;
        // F_xx = Pi_xx/rho with Pi_xx = rho theta p* + p_s - eta_b div - eta S_xx.
        const auto tr = o.model.transport(u.n0 * rho, 1.0);
        const double eta = tr.eta * u.eta_scale, eta_b = tr.eta_bulk * u.eta_scale;
        const double Pi = rho * o.model.reduced_pressure(phi[i]) + ps - eta_b * div - eta * div;
        EXPECT_NEAR(b.blk.F[0][i], Pi / rho, 1e-12 * std::abs(Pi / rho)) << "phi " << phi[i];
        // (phi goes through ln rho and back: round-off of a few ulps)
        EXPECT_NEAR(b.blk.packing_work[i], ps * div, 1e-13 * std::abs(ps * div))
            << "phi " << phi[i];
    }
    EXPECT_EQ(b.blk.packing_work[0], 0.0);
    EXPECT_NEAR(b.blk.packing_work[4], 17.0 * div, 1e-12); // K T_g/T_H at the limit
}

// A shear wave u_y(x) has no divergence: the shock viscosity leaves its tendencies alone to
// round-off. A compression wave u_x(x) gets an extra bulk stress where it compresses.
TEST(ClusterClosure, ShockViscosityActsOnlyWhereTheFlowCompresses) {
    const Hydrodynamics plain(options(0.0, 0.0)), shocked(options(10.0, 0.0));
    const auto& g = plain.grid();
    const int n = g.points_per_side();
    for (std::size_t component : {1u, 2u}) { // u_x: compression wave; u_y: shear wave
        std::vector<double> y(plain.size(), 0.0), f0(plain.size()), f1(plain.size());
        auto w = g.real_field();
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                w[static_cast<std::size_t>(j * n + i)] =
                    0.3 * std::sin(2 * std::numbers::pi * i / n);
        plain.from_real(w, component, y.data());
        plain.rhs(y.data(), f0.data());
        shocked.rhs(y.data(), f1.data());
        double diff = 0.0, scale = 0.0;
        for (std::size_t i = 0; i < plain.clock_index(); ++i) {
            diff = std::max(diff, std::abs(f1[i] - f0[i]));
            scale = std::max(scale, std::abs(f0[i]));
        }
        if (component == 2)
            EXPECT_LT(diff, 1e-13 * scale) << "shear wave";
        else
            EXPECT_GT(diff, 1e-3 * scale) << "compression wave";
    }
    // The homogeneous cooling state is a fixed point with the whole closure on.
    const Hydrodynamics closed(options(10.0, 10.0));
    std::vector<double> y(closed.size(), 0.0), f(closed.size());
    closed.rhs(y.data(), f.data());
    double worst = 0.0;
    for (std::size_t i = 0; i < closed.clock_index(); ++i) worst = std::max(worst, std::abs(f[i]));
    EXPECT_LT(worst, 1e-12);
    EXPECT_EQ(f.back(), 0.0); // nothing stored in the packed phase
    EXPECT_EQ(closed.size(), plain.size() + 1);
}

// The advective limit of a gas at rest is 1/(k_max sqrt(d) c~), c~^2 = theta c^2/2; the
// shock limit is infinite without compression; a uniform gas's cooling limit is 2/zeta*.
TEST(ClusterClosure, StepLimitsOfTheHomogeneousState) {
    const Hydrodynamics h(options(10.0, 10.0));
    std::vector<double> y(h.size(), 0.0);
    const auto lim = h.step_limits(y.data(), true);
    const auto m = options(0, 0).model;
    const double c = std::sqrt(0.5 * m.sound_speed_squared(0.25));
    EXPECT_NEAR(lim.advective, 1.0 / (h.grid().k_max() * std::sqrt(2.0) * c), 1e-12);
    EXPECT_TRUE(std::isinf(lim.shock));
    EXPECT_NEAR(lim.cooling, 2.0 / h.zeta_star(), 1e-9);
    // The ImEx split's implicit part takes the uniform gas's whole diffusion: the explicit
    // remainder is the bulk viscosity's and (2 - 2/d - 1) eta's, not infinite.
    const auto erk = h.step_limits(y.data(), false);
    EXPECT_LT(erk.diffusive, lim.diffusive);
}

// The packed-phase pressure's potential psi(rho) = rho int_{rho_s}^rho p_s(r)/r^2 dr of a
// uniform gas packed past the onset, against that integral by the midpoint rule (psi'' = p'/rho
// is what makes d<psi>/dt the work -<p_s div u>).
TEST(ClusterClosure, PackingPotentialIsTheIntegralOfThePressure) {
    const Hydrodynamics h(options(0.0, 10.0));
    const double phi = 0.88, rho = phi / 0.25;
    std::vector<double> y(h.size(), 0.0), f(h.size());
    auto a = h.grid().real_field(std::log(rho));
    h.from_real(a, 0, y.data());
    h.rhs(y.data(), f.data()); // sets the strength K (n_max/n0) T_g/T_H at this state
    const double onset = physics::torquato_close_packing(2);
    const double span = physics::crystalline_close_packing(2) - onset;
    // T_g/T_H = theta = 1 at rest: strength K n_max/n0.
    const double strength = 10.0 * (onset + span) / 0.25;
    const double rs = onset / 0.25;
    const int m = 200000;
    double integral = 0.0;
    for (int i = 0; i < m; ++i) {
        const double r = rs + (rho - rs) * (i + 0.5) / m;
        const double x = (0.25 * r - onset) / span;
        integral += strength * x * x / (r * r) * (rho - rs) / m;
    }
    EXPECT_NEAR(h.packing_potential(y.data()), rho * integral, 1e-8 * rho * integral);
    EXPECT_GT(integral, 0.0);
}

// The Knudsen limit (continuum.knudsen_limit): where the local mean free path l = l0 chi0/(rho
// chi) is at most c_K cells the stress is Enskog's bit for bit; beyond, the coefficients are
// those of a path that never exceeds 2 c_K h. In a dilute gas eta does not depend on n, so the
// kinematic viscosity eta/rho grows like l: with the limit it stays below its value at
// l = 2 c_K h (within the few per cent the collisional parts add at that density).
TEST(ClusterClosure, KnudsenLimitActsOnlyWhereTheMeanFreePathPassesTheCells) {
    const auto o = options(0.0, 0.0);
    const auto u = reduced_units(o.model, o.phi0, true);
    const double h = o.L / o.grid / u.l0; // grid spacing in l0
    auto plain = local_constants(o, u, 1.0), limited = plain;
    limited.knudsen_length = 1.0 * h;
    // l = c_K h where rho chi(phi0 rho) = chi0/(c_K h): bisection in rho.
    auto ell = [&](double phi) { return u.chi0 / (phi / o.phi0 * o.model.chi(phi)); };
    double lo = 1e-8, hi = o.phi0;
    for (int i = 0; i < 200; ++i) (ell(0.5 * (lo + hi)) > h ? lo : hi) = 0.5 * (lo + hi);
    const double phi_k = hi; // the densest phi at which the limit acts
    ASSERT_GT(phi_k, 1e-3);
    ASSERT_LT(phi_k, o.phi0); // the mean state is below the limit: the HCS is untouched
    const std::array<double, Block::n> phi{o.phi0, 1.0001 * phi_k, 0.5 * phi_k, 1e-2 * phi_k,
                                           1e-4 * phi_k};
    const double div = -0.3; // a compression: bulk and shear viscosity both act
    Block a(phi, o.phi0, div), b(phi, o.phi0, div);
    double clock = 0, loss = 0;
    ASSERT_TRUE((local_terms<2>(plain, a.blk, Block::n, clock, loss)));
    ASSERT_TRUE((local_terms<2>(limited, b.blk, Block::n, clock, loss)));
    for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(a.blk.F[0][i], b.blk.F[0][i]) << phi[i];
    // The viscous part of F_xx = Pi_xx/rho is -(eta_b + eta) div/rho (S_xx = div at d = 2).
    auto viscous = [&](const Block& blk, std::size_t i) {
        return blk.blk.F[0][i] - o.model.reduced_pressure(phi[i]); // theta = 1
    };
    const double nu_k = viscous(a, 1); // the kinematic viscosity's stress where l = c_K h
    for (std::size_t i = 2; i < Block::n; ++i) {
        const double x = ell(phi[i]) / h;
        EXPECT_GT(x, 1.9) << phi[i];
        EXPECT_LT(viscous(b, i), viscous(a, i)) << phi[i]; // limited: less stress
        EXPECT_NEAR(viscous(b, i) / viscous(a, i), (1.0 + std::tanh(x - 1.0)) / x, 1e-12) << phi[i];
        // eta/rho at the limit is at most twice its value where l = c_K h.
        EXPECT_LT(std::abs(viscous(b, i)), 2.0 * 1.03 * std::abs(nu_k)) << phi[i];
    }
    // Unlimited, the sparsest cell's kinematic viscosity is about l/(c_K h) times larger.
    EXPECT_GT(std::abs(viscous(a, 4)), 1e3 * std::abs(nu_k));
}

// The Knudsen limit in the solver: the HCS stays a fixed point, and a dilute uniform gas's
// explicit diffusive limit (on its grid, the limited coefficients) rises by the factor l/l_K.
TEST(ClusterClosure, KnudsenLimitRaisesTheDiluteGasDiffusiveLimit) {
    auto o = options(10.0, 10.0);
    auto k = o;
    k.knudsen_limit = 1.0;
    const Hydrodynamics plain(o), limited(k);
    std::vector<double> y(plain.size(), 0.0), f(plain.size());
    limited.rhs(y.data(), f.data());
    double worst = 0.0;
    for (std::size_t i = 0; i < limited.clock_index(); ++i) worst = std::max(worst, std::abs(f[i]));
    EXPECT_LT(worst, 1e-12);
    EXPECT_EQ(plain.step_limits(y.data(), false).diffusive,
              limited.step_limits(y.data(), false).diffusive);
    // A uniform gas at phi = 0.0025 (rho = 0.01): l ~ 100 l0, cells of 6.3 l0 here.
    auto a = plain.grid().real_field(std::log(0.01));
    plain.from_real(a, 0, y.data());
    const double before = plain.step_limits(y.data(), false).diffusive;
    const double after = limited.step_limits(y.data(), false).diffusive;
    const auto u = reduced_units(o.model, o.phi0, true);
    const double x = u.chi0 / (0.01 * o.model.chi(0.0025)) / (o.L / o.grid / u.l0);
    EXPECT_GT(x, 5.0);
    EXPECT_NEAR(after / before, x / (1.0 + std::tanh(x - 1.0)), 1e-9 * after / before);
}

// The note a run prints when the limit acts at the mean state: phi = 0.05 (l0 = 5.78 sigma) on
// cells of 4 sigma, not on cells of 8 sigma nor with the limit off.
TEST(ClusterClosure, KnudsenNoteNamesTheMeanStateOnlyWhereItIsLimited) {
    ContinuumConfig c;
    c.system.phi = 0.05;
    c.system.L = 256.0;
    c.hydro = options(10.0, 30.0);
    c.hydro.phi0 = 0.05;
    c.hydro.L = 256.0;
    c.hydro.knudsen_limit = 1.0;
    c.hydro.grid = 64;
    const auto note = knudsen_note(c);
    EXPECT_NE(note.find("continuum.knudsen_limit"), std::string::npos) << note;
    EXPECT_NE(note.find("mean free path 5.7"), std::string::npos) << note;
    c.hydro.grid = 32;
    EXPECT_EQ(knudsen_note(c), "");
    c.hydro.grid = 64;
    c.hydro.knudsen_limit = 0.0;
    EXPECT_EQ(knudsen_note(c), "");
}
