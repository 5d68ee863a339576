#pragma once
// The [system] section every kind of run shares: dimension, size, density, restitution, seed.

#include "granflow/scene.hpp"

#include <cstdint>

namespace granflow {

struct SystemConfig {
    int dimension = 2;
    std::int64_t N = 0; // number of particles (0 when a continuum scene gives phi alone)
    double L = 0.0;     // box side, sigma = 1
    double phi = 0.0;   // volume fraction
    double n = 0.0;     // number density
    double alpha = 1.0; // restitution coefficient
    std::uint64_t seed = 1;
};

// Reads [system]: dimension (2 or 3), N, one of L / phi, one of alpha / epsilon, seed.
// need_particle_count: N is required (particle and coupled runs); otherwise two of N, L, phi.
SystemConfig read_system(const Scene& scene, bool need_particle_count);

} // namespace granflow
