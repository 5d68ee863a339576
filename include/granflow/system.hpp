#pragma once
// The system and its boundary as plain values: what every solver needs to know about the gas
// and its box, with no scene reading (system_config.hpp reads them from a scene).

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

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

// The [boundary] section, shared by particles and continuum: where the walls are and what
// they do. Walls 2k (at x_k = 0) and 2k + 1 (at x_k = L) on every axis k that has walls.
struct WallConfig {
    std::string kind = "periodic"; // periodic, channel (walls across x only) or box (every axis)
    std::array<bool, 3> axes{};    // axes with walls
    // Per wall, in units of T0 (the initial temperature): 0 = specular (elastic), > 0 = a
    // thermal wall at that temperature.
    std::array<double, 6> temperature{};
    bool slip = false; // continuum only: thermal walls let the tangential velocity slip
    // Continuum only: thermal walls with the Maxwell-Smoluchowski temperature jump (full
    // accommodation) instead of T = T_w at the wall.
    bool temperature_jump = false;
    bool any() const { return axes[0] || axes[1] || axes[2]; }
    bool thermal(std::size_t w) const { return temperature[w] > 0.0; }
    bool any_thermal() const {
        for (double t : temperature)
            if (t > 0.0) return true;
        return false;
    }
};

} // namespace granflow
