#pragma once
// Reads the [system] and [boundary] sections every kind of run shares (the values are the
// plain structs of system.hpp).

#include "granflow/scene.hpp"
#include "granflow/system.hpp"

#include <array>
#include <cstdint>
#include <string>

namespace granflow {

// Reads [system]: dimension (2 or 3), N, one of L / phi, one of alpha / epsilon, seed.
// need_particle_count: N is required (particle and coupled runs); otherwise two of N, L, phi.
SystemConfig read_system(const Scene& scene, bool need_particle_count);

// run.tau_end, finite and positive.
double read_tau_end(const Scene& scene);
// A series every series_dtau to tau_end: at most this many points (a schedule that cannot
// finish, or cannot be stored, is refused before it starts).
constexpr double kMaxSeriesPoints = 1e7;
void check_series_spacing(const Scene& scene, double tau_end, double series_dtau);

// Reads boundary.kind, boundary.wall_temperature (one value, or one per wall in the order
// x = 0, x = L, y = 0, y = L[, z = 0, z = L]; 0 = specular), boundary.slip and
// boundary.temperature_jump.
WallConfig read_walls(const Scene& scene, int dimension);

} // namespace granflow
