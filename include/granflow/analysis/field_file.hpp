#pragma once
// Frames of grid fields from a granflow output, particles.h5 (coarse-grained n, g, e) or
// continuum.h5 (n, theta, u), as the GridFields the analysis takes. Velocity and energy units
// differ between the two (the particles' rescaled units, the continuum's T_H) but every
// analysed quantity is normalised by the frame's own temperature, and ln(E/E(0)) ties each
// frame to the initial energy.

#include "granflow/analysis/structure_factors.hpp"

#include <string>
#include <vector>

namespace granflow::analysis {

struct FieldFile {
    std::string path;
    std::string kind; // "particles" or "continuum"
    int d = 2, M = 0;
    double L = 0.0, alpha = 1.0, phi = 0.0;
    long long N = 0; // particles (0 if the scene gave none)
    std::vector<double> tau, ln_energy_ratio;
    std::size_t frames() const { return tau.size(); }
    // How closely frames of equal tau agree: particles reach a tau to within one collision,
    // 2/N, so frames match within a few of those; continuum frames sit on their tau.
    double tau_resolution() const { return N > 0 ? 4.0 / static_cast<double>(N) : 1e-6; }
    GridFields frame(std::size_t k) const;

    // Raw datasets, kept once read.
    std::vector<double> n_, a_, b_, c_; // particles: n, g, e; continuum: n, theta, u
};

// Throws InputError naming the file when it is missing, unreadable or holds no fields.
FieldFile open_field_file(const std::string& path);

} // namespace granflow::analysis
