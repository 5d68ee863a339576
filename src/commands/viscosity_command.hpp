#pragma once

#include <cstdint>
#include <vector>

namespace granflow {

// granflow viscosity: the particles' shear viscosity of elastic hard disks from decaying
// transverse modes (particle/shear_mode.hpp), as a mean over independent runs, beside Enskog's
// and the continuum's measured factor (continuum.dense_viscosity = "measured").
struct ViscosityOptions {
    std::vector<double> phis;
    int runs = 12;
    int n = 2500;
    double amplitude = 0.5;
    double melt = 400.0;
    std::uint64_t seed = 1; // runs use seed, seed + 1, ...
    bool json = false;
    bool quiet = false;
};

// Throws InputError on bad options.
int run_viscosity(const ViscosityOptions& options);

} // namespace granflow
