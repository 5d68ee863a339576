#pragma once

#include <optional>
#include <string>

namespace granflow {

struct DispersionOptions {
    int dimension = 2;
    double phi = 0.0;
    double alpha = 0.0;
    std::optional<double> L;
    std::string transport = "elastic_enskog";
    bool json = false;
    bool plot = true;
    bool quiet = false;
    std::string out_dir = "out/dispersion";
    // With L: the noisy linear theory's structure factors over their equilibrium values after
    // this tau, at the box's first `shells` shells k = 2 pi m/L (LinearTheory::noisy_spectra).
    std::optional<double> spectra_tau;
    int shells = 16;
    // The spectra's noise: "landau_lifshitz" (the equilibrium-like noise) or "granular" (its
    // stress part times the particles' measured ratio, physics::measured_stress_noise_ratio).
    std::string noise = "landau_lifshitz";
};

// Throws InputError on bad options.
int run_dispersion(const DispersionOptions& options);

} // namespace granflow
