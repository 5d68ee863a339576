#pragma once
// Linear theory around the homogeneous cooling state (docs/physics.md section 5), built from the
// same GasModel the nonlinear solver uses. Fields are scaled by the HCS, delta rho = dn/n, w =
// u/v0(t), theta = dT/T(t), and time is the collision clock tau, so a Fourier mode of wavenumber k
// evolves as exp(M(k) tau) with constant M:
//
//   d(delta rho)/dtau = -i k l0 w_par
//   d(w_perp)/dtau    = (zeta*/2 - nu_hat k^2) w_perp
//   d(w_par)/dtau     = -(i k l0/2)(C_n delta rho + p* theta) + (zeta*/2 - nu_l k^2) w_par
//   d(theta)/dtau     = -(2/d) p* i k l0 w_par - (zeta* g_n + b k^2) delta rho
//                       - (zeta*/2 + c k^2) theta
//
// with zeta* = zeta/omega, l0 = v0/omega, nu_hat = eta/(n omega), nu_l = [eta(2 - 2/d) + eta_b]/(n
// omega), c = 2 kappa/(d n omega), b = 2 mu/(d T omega), all at the HCS (T = 1 without loss: every
// ratio is independent of T). Wavenumbers are reported as q = k sigma/sqrt(gamma0).

#include "granflow/physics/gas_model.hpp"

#include <array>
#include <complex>
#include <optional>
#include <vector>

namespace granflow {

// The coefficients of M(k) above at the HCS of `model` at volume fraction phi (time tau, k in
// 1/sigma; every ratio is independent of T). LinearTheory and the solver's linearised
// equations (Hydrodynamics, continuum.equations = "linearised") both take them from here.
struct LinearCoefficients {
    int d = 2;
    double zeta_star = 0, nu_hat = 0, nu_long = 0, conduction = 0, mu_term = 0;
    double p_star = 1, c_n = 1, g_n = 1;
    double l0 = 1, t0 = 1; // mean free path and time at T = 1
};
LinearCoefficients linear_coefficients(const physics::GasModel& model, double phi);

struct ModeRates {
    double q;     // k / sqrt(gamma0)
    double shear; // z_perp
    double heat;  // z_H (real)
    std::complex<double> sound_plus, sound_minus;
};

// Factors on the noise of LinearTheory::noisy_spectra: `stress` on the random stress's,
// `heat` on the random heat flux's.
struct NoiseScale {
    double stress = 1.0, heat = 1.0;
};

class LinearTheory {
  public:
    LinearTheory(const physics::GasModel& model, double phi);

    // zeta*/2 of the model: docs/physics.md's gamma0, times (1 + 3 a2/16) for garzo_dufty.
    double gamma0() const { return gamma0_; }
    double zeta_star() const { return c_.zeta_star; }
    double nu_hat() const { return c_.nu_hat; }     // nu t0 / sigma^2
    double mean_free_path() const { return c_.l0; } // l0 = v0 t0
    double mean_free_time() const { return c_.t0; } // t0 = 1/omega at T = 1

    // The 3x3 longitudinal block for (delta rho, w_par, theta) and the shear rate, per tau.
    std::vector<std::complex<double>> longitudinal_eigenvalues(double k) const;
    double shear_rate(double k) const;
    // Eigenvalues with their eigenvectors (delta rho, w_par, theta), for initial conditions.
    struct Mode {
        std::complex<double> rate;
        std::array<std::complex<double>, 3> vector;
    };
    std::vector<Mode> longitudinal_modes(double k) const;
    ModeRates rates_at_q(double q) const;

    // Structure factors of a mode k after tau, relative to their equilibrium values, with the
    // equilibrium-like noise of docs/physics.md section 5: the noise that holds the elastic
    // gas (alpha = 1, same phi) at equilibrium, Q = -(M_el S_eq + S_eq M_el^+), drives the
    // linearised cooling gas from S(0) = S_eq, so S(tau) = e^{M tau} S_eq e^{M^+ tau} +
    // int_0^tau e^{M s} Q e^{M^+ s} ds (in the eigenbasis of M, exactly). S_eq per mode is
    // diag(S(0) = 1/C_n, 1/2, 2/d) in (delta rho, w_par, theta) (w = u/v0, v0^2 = 2T/m). The
    // shear ratio is the closed form [k^2 - k_perp^2 e^{2 z tau}]/(k^2 - k_perp^2).
    // `noise` scales that noise's parts: `stress` the random stress's (w_par and w_perp rows),
    // `heat` the random heat flux's (theta row), e.g. by the particles' measured ratios
    // (particle/hcs_noise.hpp); {1, 1} is the equilibrium-like noise.
    struct NoisySpectra {
        double nn, par, perp, ee; // S_nn, S_par, S_perp, S_thetatheta over their S_eq
    };
    NoisySpectra noisy_spectra(double k, double tau, NoiseScale noise = {}) const;

    // Thresholds (as q): roots of z_perp and z_H found numerically, and the closed forms
    // k_perp^2 = n zeta/(2 eta), k_H^2 = (d n zeta/4)(2 g_n p* - C_n)/(C_n kappa - (n p*/T) mu).
    double q_perp_star() const;
    std::optional<double> q_heat_star() const;
    double q_perp_star_closed_form() const;
    std::optional<double> q_heat_star_closed_form() const;

    // For a periodic box of side L: q_m = (2 pi/L)/sqrt(gamma0), onset tau = 1/z(k_m) where
    // the mode is unstable, and tau_tr = L^2/(64 nu t0).
    struct Box {
        double q_m;
        std::optional<double> tau_perp, tau_heat;
        double tau_transition;
    };
    Box box(double L) const;

  private:
    physics::GasModel model_;
    double n_;
    LinearCoefficients c_;
    double gamma0_;
};

} // namespace granflow
