#pragma once
// Pointwise kinetic theory of smooth inelastic hard disks (d = 2) and spheres (d = 3).
// Units: sigma = 1, m = 1, k_B = 1 (docs/physics.md section 1). Every formula cites the section of
// docs/physics.md it implements. These functions are the single source of truth used by the
// particle engine's checks, the continuum solver, the linear theory and the tests.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace granflow::physics {

// v_d: volume of a particle of unit diameter (docs/physics.md section 1).
inline double particle_volume(int d) {
    return d == 2 ? std::numbers::pi / 4.0 : std::numbers::pi / 6.0;
}

inline double volume_fraction(int d, double number_density) {
    return number_density * particle_volume(d);
}

inline double number_density(int d, double phi) {
    return phi / particle_volume(d);
}

// chi(phi): pair correlation at contact. 2D Henderson (1 - 7 phi/16)/(1 - phi)^2, 3D
// Carnahan-Starling (1 - phi/2)/(1 - phi)^3 (docs/physics.md section 2), both of the form
// q/r with q = 1 - (q1/q0) phi and r = (1 - phi)^2 (1 - c3 phi); d ln chi/d phi =
// -q1/(q0 - q1 phi) + r1/(1 - phi). The solver's block kernel (GasModel::local_block) evaluates
// the same form from these constants (chi = q^2/(q r), 1/chi = r^2/(q r) from one division);
// tests/core/test_gas_model.cpp checks that the two agree for every model and contact value.
struct ContactValueForm {
    double q1, q0, c3, r1;
};
inline ContactValueForm contact_value_form(int d) {
    if (d == 2) return {7.0, 16.0, 0.0, 2.0};
    return {0.5, 1.0, 1.0, 3.0};
}
inline double contact_value(int d, double phi) {
    const auto f = contact_value_form(d);
    // q1 phi/q0 in this order: 7 phi/16 is rounded once, as the formula is usually written.
    return (1.0 - f.q1 * phi / f.q0) / ((1.0 - phi) * (1.0 - phi) * (1.0 - f.c3 * phi));
}

// d ln chi / d phi, analytic derivative of contact_value.
inline double contact_value_log_derivative(int d, double phi) {
    const auto f = contact_value_form(d);
    return -f.q1 / (f.q0 - f.q1 * phi) + f.r1 / (1.0 - phi);
}

// Torquato's contact value (PRE 51, 3170, 1995): the fluid branch (Henderson, Carnahan-Starling)
// up to freezing phi_f, then chi_f (phi_c - phi_f)/(phi_c - phi) with its pole at random close
// packing phi_c: 2D phi_f = 0.69, phi_c = 0.82; 3D phi_f = 0.49, phi_c = 0.64. Beyond
// 1 - 1e-6 of phi_c the pole is held at that value (a state there is already unphysical).
inline double torquato_freezing(int d) {
    return d == 2 ? 0.69 : 0.49;
}
inline double torquato_close_packing(int d) {
    return d == 2 ? 0.82 : 0.64;
}
// The densest packing of equal disks or spheres: hexagonal pi/(2 sqrt 3) = 0.9069 in 2D, fcc
// pi/(3 sqrt 2) = 0.7405 in 3D. The cold clusters of an inelastic gas crystallise: their
// coarse-grained volume fraction reaches it (docs/physics.md section 4).
inline double crystalline_close_packing(int d) {
    return d == 2 ? std::numbers::pi / (2.0 * std::sqrt(3.0))
                  : std::numbers::pi / (3.0 * std::sqrt(2.0));
}
inline double contact_value_torquato(int d, double phi) {
    const double pf = torquato_freezing(d), pc = torquato_close_packing(d);
    if (phi <= pf) return contact_value(d, phi);
    return contact_value(d, pf) * (pc - pf) / std::max(pc - phi, 1e-6 * pc);
}
inline double contact_value_torquato_log_derivative(int d, double phi) {
    const double pf = torquato_freezing(d), pc = torquato_close_packing(d);
    if (phi <= pf) return contact_value_log_derivative(d, phi);
    return 1.0 / std::max(pc - phi, 1e-6 * pc);
}

// 2^{d-2} (1 + alpha): the collisional part of p* per unit phi chi.
inline double collisional_pressure_coefficient(int d, double alpha) {
    return (d == 2 ? 1.0 : 2.0) * (1.0 + alpha);
}

// p* = p/(nT) = 1 + 2^{d-2} (1 + alpha) phi chi (section 4).
inline double reduced_pressure(int d, double phi, double alpha) {
    return 1.0 + collisional_pressure_coefficient(d, alpha) * phi * contact_value(d, phi);
}

// v_0 = sqrt(2T/m).
inline double thermal_speed(double T) {
    return std::sqrt(2.0 * T);
}

// The geometric prefactor of the Enskog collision frequency: 2D sqrt(2 pi), 3D 2 sqrt(2 pi).
inline double collision_frequency_prefactor(int d) {
    return d == 2 ? std::sqrt(2.0 * std::numbers::pi) : 2.0 * std::sqrt(2.0 * std::numbers::pi);
}

// Enskog collision frequency per particle omega (section 2) with the fluid's contact value:
// 2D sqrt(2 pi) n sigma chi v_0, 3D 2 sqrt(2 pi) n sigma^2 chi v_0. GasModel::collision_frequency
// is the same with the model's chi.
inline double collision_frequency(int d, double n, double T) {
    const double phi = volume_fraction(d, n);
    return collision_frequency_prefactor(d) * n * contact_value(d, phi) * thermal_speed(T);
}

// gamma_0 = (1 - alpha^2)/(2d): fractional energy loss per collision per particle (section 2).
inline double gamma0(int d, double alpha) {
    return (1.0 - alpha * alpha) / (2.0 * d);
}

// a_2(alpha): first Sonine coefficient of the HCS (van Noije & Ernst 1998), section 2.
inline double sonine_a2(int d, double alpha) {
    const double num = 16.0 * (1.0 - alpha) * (1.0 - 2.0 * alpha * alpha);
    const double den =
        9.0 + 24.0 * d - alpha * (41.0 - 8.0 * d) + 30.0 * (1.0 - alpha) * alpha * alpha;
    return num / den;
}

// The first Sonine corrections of the HCS (van Noije & Ernst 1998): the energy lost per unit
// time carries (1 + 3 a2/16), the collision frequency (1 - a2/16).
inline double sonine_cooling_factor(int d, double alpha) {
    return 1.0 + 3.0 * sonine_a2(d, alpha) / 16.0;
}
inline double sonine_collision_factor(int d, double alpha) {
    return 1.0 - sonine_a2(d, alpha) / 16.0;
}

// -d ln T / d tau of the particles' HCS, tau = collisions per particle: to first Sonine order
// the ratio of the two factors above (docs/physics.md section 2: physics texts often quote the
// numerator alone; the two differ by a2/16, about 0.2 % at alpha = 0.9). This is the Haff line
// the analysis draws for particle runs. A continuum model's own rate per collision is
// GasModel::decay_per_collision (2 gamma0 for elastic_enskog, 2 gamma0 (1 + 3 a2/16) for
// garzo_dufty: its clock counts the Enskog frequency without the (1 - a2/16)).
inline double hcs_decay_per_collision(int d, double alpha) {
    return 2.0 * gamma0(d, alpha) * sonine_cooling_factor(d, alpha) /
           sonine_collision_factor(d, alpha);
}

// Haff's law in real time: T(t)/T(0) = 1/(1 + t/t_e)^2 with t_e = t_0/gamma_0 (section 2).
inline double haff_temperature_ratio(double t, double t_e) {
    const double s = 1.0 + t / t_e;
    return 1.0 / (s * s);
}

} // namespace granflow::physics
