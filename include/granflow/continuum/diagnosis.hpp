#pragma once
// Why a continuum run's step size collapsed, from its densest and coldest points (shared by
// the periodic and the wall-bounded drivers).

#include <string>

namespace granflow::continuum {

// Past random close packing (2D 0.82, 3D 0.64) the Enskog equation of state no longer holds:
// its contact value diverges only at phi = 1, so nothing stops a cluster from being squeezed
// further, and the step size collapses on the stiffening pressure. Near it, a cold cluster
// freezes instead (its cooling rate grows with chi). Returns "" when neither applies.
inline std::string cluster_note(int d, double phi_max, double theta_min) {
    const double rcp = d == 2 ? 0.82 : 0.64;
    if (phi_max > rcp)
        return " (a cluster packed beyond random close packing, where the equation of state "
               "has no divergence to stop it)";
    if (phi_max > 0.9 * rcp && theta_min < 1e-2)
        return " (a cluster near close packing froze: its cooling rate grows with chi, the "
               "continuum's analogue of inelastic collapse)";
    return "";
}

} // namespace granflow::continuum
