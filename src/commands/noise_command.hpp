#pragma once

#include <cstdint>
#include <vector>

namespace granflow {

// granflow noise: the noise ratio r = D/D_LL of the particles' transverse velocity in the
// homogeneous cooling state (particle/hcs_noise.hpp), per restitution and area fraction, beside
// the linear theory's threshold and viscosity. This is the measurement behind
// physics::measured_noise_ratio (continuum.noise = "granular").
struct NoiseOptions {
    std::vector<double> alphas, phis;
    int runs = 4;
    int n = 0;                            // disks; 0: from k_over_kperp
    double k_over_kperp = 1.6;            // the box's k = 2 pi/L over the theory's k_perp* (n = 0)
    double length = 4000.0;               // collisions per particle measured per run
    double relax = 200.0;                 // inelastic collisions per particle before
    double fit_from = 0.8, fit_to = 0.25; // the window of C(c)/C(0) the decay rate is fitted in
    std::uint64_t seed = 1;
    bool json = false;
    bool quiet = false;
};

// Throws InputError on bad options.
int run_noise(const NoiseOptions& options);

} // namespace granflow
