#pragma once
// Observables measured from particle states (docs/physics.md section 3). Pure functions of
// positions and velocities, so the tests can check them on synthetic states.

#include "vec.hpp"

#include <string>
#include <vector>

namespace granflow::particle {

// a_2 = d <c^4> / ((d + 2) <c^2>^2) - 1 from the peculiar-velocity moments.
inline double sonine_a2_from_moments(int d, double v2, double v4) {
    return d * v4 / ((d + 2.0) * v2 * v2) - 1.0;
}

// Velocity distributions in units of the thermal speed v_0 = sqrt(2T): the pooled Cartesian
// components c_x on [-range, range] and the speed |c| on [0, range], each normalised as a
// probability density.
struct VelocityHistogram {
    std::vector<double> component_pdf;
    std::vector<double> speed_pdf;
    double range = 0.0;
};

template <int D>
VelocityHistogram velocity_histogram(const std::vector<Vec<D>>& v, int bins, double range);

// Cell-averaged fields on an M^d grid of cells of volume V_c = (L/M)^d, x fastest:
// n = number density, g = momentum density (D components interleaved), e = kinetic energy per
// particle (lab frame, (1/2)<v^2> in the cell), T = (2/d)(e - u^2/2) with u = g/n (0 where empty).
// Kernel "bin" counts each particle in its cell; "cic" spreads it with linear (cloud-in-cell)
// weights over the 2^d nearest cell centres. Both conserve total mass, momentum and energy.
struct CoarseFields {
    int M = 0;
    double L = 0.0;
    std::vector<double> n, g, e, T;
};

template <int D>
CoarseFields coarse_grain(const std::vector<Vec<D>>& r, const std::vector<Vec<D>>& v, double L,
                          int M, const std::string& kernel);

} // namespace granflow::particle
