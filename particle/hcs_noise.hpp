#pragma once
// The noise that drives the particles' transverse velocity in the homogeneous cooling state,
// measured the way a white-noise Langevin equation of fluctuating hydrodynamics sees it.
//
// In HCS-scaled variables (w_k = sum_i v_perp,i e^{-i k.r_i}/sqrt(N T(t)/m), time c = collisions
// per particle) a transverse
// mode of a stable box relaxes as dw/dc = -lambda w + R with <R(c) R(c')> = 2 D delta(c - c'),
// lambda = nu k^2 - zeta/2 (zeta = -d ln T/dc). Its stationary variance is D/lambda. The
// Landau-Lifshitz noise at the gas's own temperature, which holds an elastic gas at
// equilibrium, is D_LL = nu k^2 (the variance at equilibrium is 1); it gives
// van Noije's S_perp = 1/(1 - (k_perp/k)^2). The ratio the particles measure,
//
//   r = D/D_LL = lambda S_perp / (lambda + zeta/2),   S_perp = <|w_k|^2>,
//
// takes lambda from the decay of the mode's autocorrelation, zeta from the energy's decay and
// S_perp from the variance, all in the same run: no transport coefficient enters. r = 1 at
// alpha = 1 (equipartition); a cooling gas's noise is not fixed by its viscosity (Brey, Maynar,
// Garcia de Soria, PRE 79, 051305, 2009), and r is what the continuum's noise needs to hold the
// particles' S_perp (continuum.noise = "granular"). `granflow noise` runs it.

#include <cstddef>
#include <cstdint>
#include <functional>

namespace granflow::particle {

struct HcsNoiseOptions {
    std::size_t n = 2000;   // disks
    double phi = 0.245;     // area fraction
    double alpha = 0.9;     // restitution
    std::uint64_t seed = 1; // positions and velocities
    double melt = 20.0;     // elastic collisions per particle from the random start
    double relax = 200.0;   // inelastic collisions per particle before the measurement
    double length = 4000.0; // collisions per particle measured
    double sample = 0.125;  // collisions per particle between samples
    double fit_from = 0.8;  // ln C(c)/C(0) fitted where fit_to < C/C(0) < fit_from
    double fit_to = 0.25;
};

struct HcsNoise {
    double k = 0.0;              // 2 pi/L, 1/sigma
    double s_perp = 0.0;         // <|w_k|^2>, shell k (two modes, both parts)
    double s_nn = 0.0;           // <|n_k|^2>, n_k = sum_i e^{-i k.r_i}/sqrt(N): S(k) of the disks
    double s_par = 0.0;          // <|w_par,k|^2>, the longitudinal velocity (1 at equipartition)
    double s_tt = 0.0;           // <|theta_k|^2>, theta_k = sqrt(N) (dT/T)_k (1 at equipartition)
    double lambda = 0.0;         // decay rate of C(c), per collision per particle
    double intercept = 0.0;      // C(0) e^{fit's intercept}/C(0): the share that decays at lambda
    double zeta = 0.0;           // -d ln T/dc, per collision per particle
    double ratio = 0.0;          // r = lambda S_perp/(lambda + zeta/2)
    double nu = 0.0;             // (lambda + zeta/2)/k^2 in sigma sqrt(T/m) (via ds/dc)
    double collision_rate = 0.0; // dc/ds: collisions per particle per unit sigma/sqrt(T/m)
    std::size_t samples = 0;
};

// Throws std::invalid_argument for options out of range, std::runtime_error when the mode does
// not relax (the box is unstable: k below k_perp*, or too short a run for the fit).
HcsNoise measure_hcs_noise(const HcsNoiseOptions& options);

// `runs` independent runs (seeds seed, seed + 1, ...): each figure's mean with the standard error
// of r, S_perp and nu.
struct HcsNoiseEnsemble {
    HcsNoise mean;
    double ratio_se = 0.0, s_perp_se = 0.0, nu_se = 0.0, lambda_se = 0.0, s_nn_se = 0.0;
    double s_par_se = 0.0, s_tt_se = 0.0;
    int runs = 0;
};
// on_run(done), if given, after each run (progress).
HcsNoiseEnsemble measure_hcs_noise_ensemble(const HcsNoiseOptions& options, int runs,
                                            const std::function<void(int)>& on_run = {});

} // namespace granflow::particle
