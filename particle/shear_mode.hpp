#pragma once
// The particles' shear viscosity, measured the way a hydrodynamic mode sees it: an elastic hard-
// disk gas in equilibrium is given two transverse velocity modes, u_x = U sin(k y) and
// u_y = U sin(k x) with k = 2 pi/L, and their amplitudes A(t) = (2/N) sum_i v_x,i sin(k y_i)
// (and the same for u_y) decay as A = U exp(-nu k^2 s) with nu = eta/(m n) at the initial
// temperature and s = int sqrt(T(t)/T(0)) dt (eta ~ sqrt(T); the decaying modes heat the gas).
// This is where the continuum's dense-liquid correction (physics::measured_viscosity_factor)
// comes from (`granflow viscosity` runs it); tests/particle/validate_viscosity.cpp checks it
// against Enskog where Enskog holds and against that table where it does not.

#include <cstddef>
#include <cstdint>

namespace granflow::particle {

struct ShearModeOptions {
    std::size_t n = 2500;       // disks
    double phi = 0.25;          // area fraction
    std::uint64_t seed = 1;     // positions and velocities
    double amplitude = 0.5;     // U in units of sqrt(T/m)
    double melt = 400.0;        // collisions per particle before the modes are set (lattice starts)
    double fit_from = 0.9;      // fit ln(A/U) where fit_to < A/U < fit_from, up to the first
    double fit_to = 0.22313016; // time A/U falls below fit_to (e^-1.5: above the thermal noise)
};

struct ShearModeDecay {
    double nu = 0.0;        // measured kinematic viscosity, sigma sqrt(T/m) (mean of the 2 modes)
    double nu_enskog = 0.0; // Enskog's (Gass') eta/(m n) at the same phi and T
    double k = 0.0;         // wavenumber, 1/sigma
    double heating = 0.0;   // T at the end of the fit over T(0)
    std::size_t points = 0; // samples in the fits
};

// Throws std::invalid_argument for a state the initial-state generator cannot make.
ShearModeDecay measure_shear_mode_decay(const ShearModeOptions& options);

// `runs` independent runs (seeds options.seed, options.seed + 1, ...): nu/nu_Enskog as a mean
// with its standard error, beside the mean nu, Enskog's nu, k and the largest heating of any run.
struct ShearModeEnsemble {
    double ratio = 0.0, ratio_standard_error = 0.0, nu = 0.0, nu_enskog = 0.0, k = 0.0;
    double max_heating = 0.0;
};
ShearModeEnsemble measure_shear_mode_ensemble(const ShearModeOptions& options, int runs);

} // namespace granflow::particle
