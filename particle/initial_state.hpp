#pragma once
// Initial configurations (docs/physics.md section 1): non-overlapping random positions and
// Maxwellian velocities with zero total momentum and T = 1 exactly. The elastic equilibration
// that follows is the engine's job (particle_run.cpp).

#include "vec.hpp"

#include "granflow/random.hpp"

#include <vector>

namespace granflow::particle {

// Random sequential addition up to phi = 0.40 (2D) / 0.30 (3D), well below its jamming limits
// (0.547 / 0.38). Denser states start from a randomly diluted, randomly displaced triangular
// (2D) or fcc (3D) lattice, which the elastic equilibration then melts. Throws
// std::invalid_argument naming phi when no such state exists.
template <int D>
std::vector<Vec<D>> random_positions(std::size_t n, double L, Random& rng);

// Gaussian components, then the mean removed and the set scaled so that (1/N) sum v^2 = d T.
template <int D>
std::vector<Vec<D>> maxwellian_velocities(std::size_t n, double T, Random& rng);

} // namespace granflow::particle
