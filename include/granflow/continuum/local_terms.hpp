#pragma once
// The pointwise part of the nonlinear granular hydrodynamics (the equations are written in
// hydrodynamics.hpp): from the fields a = ln rho, u~, b = ln theta and their gradients at a
// block of points, the local tendencies, the stress over density F = Pi/rho and the heat flux
// G (over rho theta) whose divergences the caller takes. Shared by the periodic solver and the
// wall-bounded one, so both integrate the same equations with the same gas model.

#include "granflow/physics/gas_model.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace granflow::continuum {

// Everything the pointwise terms need besides the fields: the gas model's constants and the
// scales of the nondimensional variables.
struct LocalConstants {
    physics::GasModel model;
    physics::GasModel::TransportConstants transport;
    double phi0 = 0.25, chi0 = 1.0, zeta_star = 0.0;
    double eta_scale = 1.0, kappa_scale = 1.0, mu_scale = 0.0; // mu_scale = 0: no mu term
    bool viscous_heating = true, energy_equation = true;
    // 1 in HCS-scaled variables (u/v_H, T/T_H: the reference cools at zeta*, which adds
    // (zeta*/2) u~ to the momentum and zeta* to d ln theta); 0 with a fixed reference T0 (a gas
    // heated by walls has no homogeneous cooling state to scale by).
    double hcs = 1.0;
    // TC model (continuum.tc): 2 t_c omega_ref, with omega_ref the collision rate the local
    // clock `collide` is measured in; 0 switches it off. Set by the solver from the state.
    double tc_rate = 0.0;
    // Shock viscosity (continuum.shock_viscosity = c_q): a von Neumann-Richtmyer bulk viscosity
    // eta~_q = shock_q rho C, C the compression rate max(0, -div u~) smoothed over a cell (the
    // caller supplies it in LocalBlock::compression), with shock_q = 2 c_q h~^2 (h~ the grid
    // spacing in l0; the 2 from the pressure unit n0 T_H = rho m v_H^2/2). It acts only where
    // the flow compresses; quadratic in the velocity gradient, so absent from the linear theory
    // and zero in the HCS; it enters the stress and the viscous heating like eta_b, so energy
    // is kept. Smoothing C keeps the coefficient resolved on the grid: with the kink of max(0, .)
    // at the grid scale the discrete work and heating part and the balance breaks.
    double shock_q = 0.0;
    // Packed-phase pressure (continuum.packing_pressure = K; periodic solver): where phi passes
    // phi_s (random close packing, where Enskog's equation of state stops holding) clusters
    // meet p_s = K n_max T_g ((phi - phi_s)/(phi_max - phi_s))^2, T_g the gas's current mean
    // temperature (flow included), phi_max the crystalline close packing and n_max the number
    // density there: at phi_max it is K times the kinetic pressure of a gas packed that densely
    // at the mean temperature, whatever the cluster's own temperature (which goes to 0 there,
    // and with it the kinetic pressure), and so of the order of the ram pressure of the flows
    // that pack it, at any mean density. It does not depend
    // on the local temperature, so it acts on the flow only: the work it takes from the flow,
    // p_s div u, is stored (the solver books it beside the dissipation) and given back when a
    // cluster expands. packing_k = K (n_max/n0) T_g/T_H, set per right-hand side; 0: off.
    double packing_k = 0.0, packing_onset = 1.0, packing_span = 1.0;
    // Knudsen limit of the transport (continuum.knudsen_limit = c_K, in grid cells): where the
    // local mean free path l = l0 chi0/(rho chi) exceeds c_K h, the Navier-Stokes coefficients
    // eta, eta_b, kappa, mu (all proportional to l in a dilute gas) are those of the effective
    // path l_K = c_K h (1 + tanh(l/(c_K h) - 1)): equal to l up to c_K h, twice continuously
    // differentiable there, and never above 2 c_K h. Across a cell a gas with l > h streams
    // freely, so its kinematic viscosity ~ v l cannot act at the grid scale; left at Enskog's,
    // it sets the explicit step in the hot dilute voids between clusters (dilute_large:
    // docs/clustered_state.md). knudsen_length = c_K h~ (h~ the grid spacing in l0); 0: off.
    double knudsen_length = 0.0;
    // Which terms (continuum.implicit = "variable", an ImEx split with the variable-coefficient
    // diffusion implicit): all; all but the diffusive fluxes (viscous stress, heat flux; the
    // viscous heating stays); the diffusive fluxes alone.
    enum class Part { all, explicit_part, diffusion } part = Part::all;
};

// The units of the nondimensional variables (hydrodynamics.hpp): n0 at phi0, omega0 =
// omega(n0, T = 1), l0 = v0/omega0, and the scales that turn the gas model's coefficients at
// (n, T = 1) into the equations' eta~, kappa~, mu~.
struct ReducedUnits {
    double n0, omega0, l0, chi0, zeta_star, eta_scale, kappa_scale, mu_scale;
};
inline ReducedUnits reduced_units(const physics::GasModel& m, double phi0, bool cooling) {
    ReducedUnits u{};
    u.n0 = physics::number_density(m.d, phi0);
    u.omega0 = m.collision_frequency(u.n0, 1.0);
    u.l0 = physics::thermal_speed(1.0) / u.omega0;
    u.chi0 = m.chi(phi0);
    u.zeta_star = cooling ? m.cooling_rate(u.n0, 1.0) / u.omega0 : 0.0;
    u.eta_scale = u.omega0 / u.n0;
    u.kappa_scale = 1.0 / (u.l0 * u.l0 * u.n0 * u.omega0);
    u.mu_scale = 1.0 / (u.l0 * u.l0 * u.omega0);
    return u;
}

// The constants of both solvers' pointwise terms, filled in one place. hcs: 1 in HCS-scaled
// variables, 0 with a fixed reference temperature.
template <class Options>
LocalConstants local_constants(const Options& o, const ReducedUnits& u, double hcs) {
    LocalConstants k;
    k.model = o.model;
    k.transport = o.model.transport_constants();
    k.phi0 = o.phi0;
    k.chi0 = u.chi0;
    k.zeta_star = u.zeta_star;
    k.eta_scale = u.eta_scale;
    k.kappa_scale = u.kappa_scale;
    k.mu_scale = o.mu_term ? u.mu_scale : 0.0;
    k.viscous_heating = o.viscous_heating;
    k.energy_equation = o.energy_equation;
    k.hcs = hcs;
    return k;
}

// tc_rate for t_c in mean free times at the gas's current temperature, as the particles'
// particles.tc_relative: t_c = tc/omega(n0, T_g) with T_g = 2E/(dN) the whole kinetic energy
// per particle (flow included), so 2 t_c omega_ref = 2 tc sqrt(T_ref/T_g). mean_ratio is
// T_g/T_ref = (<rho theta> + (2/d) <rho u~^2>)/<rho> (u~ in units of sqrt(2 T_ref/m)).
inline double tc_rate_for(double tc, double mean_ratio) {
    return 2.0 * tc / std::sqrt(mean_ratio);
}

// Pointers into one block of nb points. in[f] / grad[f][j]: field f and d_j of it; out[f] the
// tendencies, F[c] the upper triangle of F_ij (row by row), G[j]. The outputs may alias the inputs:
// every input of point i is read before any output of point i is written. scratch: 11 arrays of nb
// doubles. Block arrays the pointwise kernel works in (LocalBlock::scratch).
inline constexpr std::size_t kLocalScratch = 11;

template <int D>
struct LocalBlock {
    const double* in[D + 2];
    const double* grad[D + 2][D];
    double* out[D + 2];
    double* F[D * (D + 1) / 2];
    double* G[D];
    double* scratch[kLocalScratch];
    // With the packed-phase pressure: p_s div u~ per point (nullptr: not wanted).
    double* packing_work = nullptr;
    // With the shock viscosity: the smoothed compression rate C per point.
    const double* compression = nullptr;
};

// The factor the Knudsen limit puts on the transport coefficients at rho = n/n0 with the
// contact value chi (LocalConstants::knudsen_length): l_K/l, exactly 1 where l <= c_K h.
// knudsen_length = c_K h~ in l0 (0: off), chi0 the contact value at the mean density.
inline double knudsen_factor(double knudsen_length, double chi0, double rho, double chi) {
    if (knudsen_length <= 0.0) return 1.0;
    const double x = chi0 / (rho * chi * knudsen_length); // l/(c_K h)
    return x <= 1.0 ? 1.0 : (1.0 + std::tanh(x - 1.0)) / x;
}
inline double knudsen_factor(const LocalConstants& k, double rho, double chi) {
    return knudsen_factor(k.knudsen_length, k.chi0, rho, chi);
}

// The packed-phase pressure p_s/(n0 T_H) at volume fraction phi (LocalConstants), and its
// slope d p_s/d phi (what it adds to the sound speed).
inline double packed_pressure(const LocalConstants& k, double phi) {
    const double x = std::max(0.0, phi - k.packing_onset) / k.packing_span;
    return k.packing_k * x * x;
}
inline double packed_pressure_slope(const LocalConstants& k, double phi) {
    const double x = std::max(0.0, phi - k.packing_onset) / k.packing_span;
    return 2.0 * k.packing_k * x / k.packing_span;
}

// Three passes: the exponentials (scalar library calls), the gas
// model's coefficients (GasModel::local_block), then the arithmetic, which with D fixed and
// the clock and loss written per point instead of summed is a loop the compiler vectorises.
// False when a density or temperature is not finite (clock and loss then undefined).
template <int D>
bool local_terms(const LocalConstants& k, const LocalBlock<D>& blk, std::size_t nb, double& clock,
                 double& loss) {
    constexpr std::size_t B = D + 1, NFlux = D * (D + 1) / 2;
    const double* const* val = blk.in;
    const auto& grd = blk.grad;
    double* const* ten = blk.out;
    double* const* Fo = blk.F;
    double* const* Go = blk.G;
    double* rho = blk.scratch[0];
    double* sq = blk.scratch[1];
    double* phi = blk.scratch[2];
    double* chi = blk.scratch[3];
    double* p_star = blk.scratch[4];
    double* eta_c = blk.scratch[5];
    double* eta_b_c = blk.scratch[6];
    double* kappa_c = blk.scratch[7];
    double* mu_c = blk.scratch[8];
    double* clock_p = blk.scratch[9];
    double* loss_p = blk.scratch[10];

    bool finite = true;
    for (std::size_t i = 0; i < nb; ++i) {
        rho[i] = std::exp(val[0][i]);
        sq[i] = std::exp(0.5 * val[B][i]);                    // sqrt(theta)
        finite = finite && rho[i] <= 1e300 && sq[i] <= 1e150; // false for inf and NaN
        phi[i] = k.phi0 * rho[i];
    }
    if (!finite) return false; // the caller throws, outside the parallel region
    k.model.local_block(k.transport, phi, nb, {chi, p_star, eta_c, eta_b_c, kappa_c, mu_c});
    if (k.knudsen_length > 0.0) {
        for (std::size_t i = 0; i < nb; ++i) {
            const double f = knudsen_factor(k, rho[i], chi[i]);
            eta_c[i] *= f;
            eta_b_c[i] *= f;
            kappa_c[i] *= f;
            mu_c[i] *= f;
        }
    }
    // The TC model's counterpart: a collision dissipates only if neither partner collided
    // within t_c; for collisions at the local rate omega as a Poisson process that is the
    // fraction exp(-2 t_c omega) of them (the clock still counts every collision). Kept in
    // clock_p until the arithmetic pass reads it, so that pass has no library call and
    // vectorises.
    if (k.tc_rate > 0.0) {
        const double inv_chi0_tc = k.tc_rate / k.chi0;
        for (std::size_t i = 0; i < nb; ++i)
            clock_p[i] = std::exp(-inv_chi0_tc * rho[i] * chi[i] * sq[i]);
    } else {
        std::fill(clock_p, clock_p + nb, 1.0);
    }

    const double zeta = k.zeta_star, inv_chi0 = 1.0 / k.chi0, two_over_d = 2.0 / D;
    const double es = k.eta_scale, ks = k.kappa_scale, ms = k.mu_scale, hcs = k.hcs;
    // Switches as factors (zeta* is already 0 without cooling): branch-free, so vectorisable.
    const double heating = k.viscous_heating ? 1.0 : 0.0;
    const double energy = k.energy_equation ? 1.0 : 0.0;
    // The ImEx split's parts as factors: the diffusive fluxes, the rest.
    const double visc = k.part == LocalConstants::Part::explicit_part ? 0.0 : 1.0;
    const double rest = k.part == LocalConstants::Part::diffusion ? 0.0 : 1.0;
    // Upper-triangle index pairs of the symmetric flux F_ij.
    constexpr auto pairs = [] {
        std::array<std::array<std::size_t, 2>, NFlux> t{};
        std::size_t c = 0;
        for (std::size_t a = 0; a < D; ++a)
            for (std::size_t j = a; j < D; ++j) t[c++] = {a, j};
        return t;
    }();
#pragma GCC ivdep
    for (std::size_t i = 0; i < nb; ++i) {
        const double r = rho[i], s = sq[i], theta = s * s;
        const double inv_rho = 1.0 / r, inv_rho_theta = inv_rho / theta;
        const double eta = eta_c[i] * s * es;
        const double kappa = kappa_c[i] * s * ks, mu = mu_c[i] * theta * s * ms;
        double u[D], ga[D], gb[D], G[D][D]; // G[j][a] = d_j u_a
        for (std::size_t a = 0; a < D; ++a) {
            u[a] = val[1 + a][i];
            ga[a] = grd[0][a][i];
            gb[a] = grd[B][a][i];
        }
        for (std::size_t a = 0; a < D; ++a)
            for (std::size_t j = 0; j < D; ++j) G[j][a] = grd[1 + a][j][i];
        double div = 0.0, adv_a = 0.0, adv_b = 0.0;
        for (std::size_t a = 0; a < D; ++a) {
            div += G[a][a];
            adv_a += u[a] * ga[a];
            adv_b += u[a] * gb[a];
        }
        const double eta_b =
            eta_b_c[i] * s * es + (blk.compression ? k.shock_q * r * blk.compression[i] : 0.0);
        // Traceless strain S, stress over density F = Pi/rho (docs/physics.md section 4).
        const double ps = packed_pressure(k, phi[i]);
        if (blk.packing_work) blk.packing_work[i] = rest * ps * div;
        double F[D][D], SS = 0.0;
        for (std::size_t a = 0; a < D; ++a)
            for (std::size_t j = 0; j < D; ++j) {
                const double S = G[a][j] + G[j][a] - (a == j ? two_over_d * div : 0.0);
                SS += S * S;
                const double Pi =
                    (a == j ? rest * (r * theta * p_star[i] + ps) - visc * eta_b * div : 0.0) -
                    visc * eta * S;
                F[a][j] = Pi * inv_rho;
            }
        for (std::size_t c = 0; c < NFlux; ++c) Fo[c][i] = F[pairs[c][0]][pairs[c][1]];
        // Continuity and momentum, pointwise parts.
        ten[0][i] = rest * (-adv_a - div);
        for (std::size_t a = 0; a < D; ++a) {
            double adv = 0.0, fa = 0.0;
            for (std::size_t j = 0; j < D; ++j) {
                adv += u[j] * G[j][a];
                fa += F[a][j] * ga[j];
            }
            ten[1 + a][i] = rest * (-adv + hcs * 0.5 * zeta * u[a]) - 0.5 * fa;
        }
        // Energy, pointwise part, and the heat flux over (rho theta).
        const double collide = r * chi[i] * inv_chi0 * s; // local collision rate / omega_H
        const double inelastic = clock_p[i];              // the TC model's fraction (above)
        double rb = -adv_b - two_over_d * p_star[i] * div + zeta * (hcs - inelastic * collide) +
                    heating * two_over_d * (0.5 * eta * SS + eta_b * div * div) * inv_rho_theta;
        double gdot = 0.0;
        for (std::size_t j = 0; j < D; ++j) {
            const double Gj = visc * energy * (kappa * inv_rho * gb[j] + mu / theta * ga[j]);
            Go[j][i] = Gj;
            gdot += Gj * (ga[j] + gb[j]);
        }
        ten[B][i] = energy * rest * rb + two_over_d * gdot;
        clock_p[i] = rest * collide;
        loss_p[i] = rest * inelastic * collide * r * theta;
    }
    for (std::size_t i = 0; i < nb; ++i) {
        clock += clock_p[i];
        loss += loss_p[i];
    }
    return true;
}

} // namespace granflow::continuum
