#pragma once
// Why a continuum run's step size collapsed, from its densest, coldest and fastest points
// (shared by the periodic and the wall-bounded drivers).

#include "granflow/continuum/local_terms.hpp"
#include "granflow/physics/gas_model.hpp"

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace granflow::continuum {

// The cluster closure a run had (docs/physics.md section 4): shock viscosity, packed-phase
// pressure and its close packing phi_max; all off for the wall solver.
struct ClosureInUse {
    bool shock = false, packing = false;
    double packing_limit = 1.0;
    // The Knudsen limit's length c_K h in units of l0 (local_terms.hpp); 0: off.
    double knudsen_length = 0.0;
};

// The factor the Knudsen limit puts on the transport at phi (local_terms.hpp knudsen_factor,
// with the model's contact value): 1 where the mean free path is within c_K h.
inline double knudsen_cut(const physics::GasModel& m, double phi0, double phi,
                          double knudsen_length) {
    return knudsen_factor(knudsen_length, m.chi(phi0), phi / phi0, m.chi(phi));
}

// Past random close packing (2D 0.82, 3D 0.64) the Enskog equation of state no longer holds:
// Henderson's contact value diverges only at phi = 1, so without the packed-phase pressure
// nothing stops a cluster from being squeezed further, and the step size collapses on the
// stiffening pressure. With it, a point past its close packing means the flows packing the
// cluster beat K. Torquato's contact value has its pole at random close packing, so a point
// beyond it means the step crossed the pole (a cluster narrower than the grid resolves). Near
// it, a cold cluster freezes instead (its cooling rate grows with chi). Returns "" when none
// applies.
inline std::string cluster_note(int d, double phi_max, double theta_min, bool torquato,
                                const ClosureInUse& closure = {}) {
    const double rcp = physics::torquato_close_packing(d);
    if (closure.packing && phi_max > closure.packing_limit)
        return " (a cluster packed past the packed-phase pressure's close packing: the flows "
               "that pack it beat it; raise continuum.packing_pressure or refine the grid)";
    if (phi_max > rcp && torquato)
        return " (a cluster stepped past the pole of Torquato's contact value at random close "
               "packing: it is narrower than the grid resolves; refine the grid, or use the "
               "fluid contact value with continuum.packing_pressure)";
    if (phi_max > rcp && !closure.packing)
        return " (a cluster packed beyond random close packing, where the equation of state "
               "has no divergence to stop it; continuum.packing_pressure, the packed-phase "
               "pressure, does)";
    if (phi_max > 0.9 * rcp && theta_min < 1e-2 && !closure.packing)
        return " (a cluster near close packing froze: its cooling rate grows with chi, the "
               "continuum's analogue of inelastic collapse; continuum.tc, the TC model, caps "
               "it)";
    return "";
}

// Mach number |u|/c at a point (u~ in units of sqrt(2 T_ref/m), theta = T/T_ref, c the
// adiabatic sound speed of the equation of state).
inline double mach_number(const physics::GasModel& m, double phi, double theta, double u2) {
    return std::sqrt(2.0 * u2 / (theta * m.sound_speed_squared(phi)));
}

// A supersonic flow (cold clusters colliding) steepens into shocks, whose width is a few mean
// free paths: below the spacing of any affordable grid. The shock viscosity spreads them over
// a few cells; without it a spectral grid has no shock capturing. Returns "" below Mach 2.
inline std::string flow_note(double mach, bool shock_viscosity = false) {
    if (mach < 2.0) return "";
    if (shock_viscosity)
        return " (the flow is supersonic there: where such flows meet, shocks steepen; raise "
               "continuum.shock_viscosity or refine the grid)";
    return " (the flow is supersonic there: where such flows meet, shocks steepen below the grid "
           "spacing, which this pseudo-spectral solver does not capture without "
           "continuum.shock_viscosity; a finer grid or continuum.tc delays it)";
}

// The last good state for a stop message, from np points of a = ln n/n0, b = ln T/T_ref and
// the velocity components u (in sqrt(2 T_ref/m)): the densest, the coldest and the fastest
// point against its sound speed, with the note on the likeliest cause. where(p) says where
// point p is; t_ref names the temperature unit ("T_H" or "T_ref").
inline std::string last_good_state(const physics::GasModel& m, int d, double phi0, std::size_t np,
                                   const double* a, const double* b,
                                   const std::vector<const double*>& u, const char* t_ref,
                                   const std::function<std::string(std::size_t)>& where,
                                   const ClosureInUse& closure = {}) {
    std::size_t amax = 0, bmin = 0, pm = 0;
    double mach = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        if (a[p] > a[amax]) amax = p;
        if (b[p] < b[bmin]) bmin = p;
        double u2 = 0.0;
        for (const double* c : u) u2 += c[p] * c[p];
        const double mp = mach_number(m, phi0 * std::exp(a[p]), std::exp(b[p]), u2);
        if (mp > mach) {
            mach = mp;
            pm = p;
        }
    }
    const double phi = phi0 * std::exp(a[amax]), theta = std::exp(b[bmin]);
    std::string note = cluster_note(d, phi, theta, m.close_packing, closure);
    if (note.empty()) {
        note = flow_note(mach, closure.shock);
        // Where the fastest flow is thin, the Knudsen limit may have taken most of its
        // viscosity (cases/continuum/unstable.toml stopped so: docs/clustered_state.md).
        const double cut =
            note.empty() ? 1.0
                         : knudsen_cut(m, phi0, phi0 * std::exp(a[pm]), closure.knudsen_length);
        if (cut < 0.5) {
            char extra[240];
            std::snprintf(extra, sizeof extra,
                          " (the Knudsen limit cuts the transport there to %.2g of Enskog's, "
                          "which on a fine grid lets such fronts steepen; "
                          "continuum.knudsen_limit = 0 turns it off)",
                          cut);
            note += extra;
        }
    }
    char text[900];
    std::snprintf(text, sizeof text,
                  "max n/n0 = %.4g (phi = %.3g) at %s, min T/%s = %.4g at %s, max Mach number "
                  "%.3g at %s%s",
                  std::exp(a[amax]), phi, where(amax).c_str(), t_ref, theta, where(bmin).c_str(),
                  mach, where(pm).c_str(), note.c_str());
    return text;
}

} // namespace granflow::continuum
