#pragma once
// The constitutive model of the granular fluid in one place (docs/physics.md section 4): equation
// of state, contact value, cooling rate and transport coefficients, as plain functions of (phi, T,
// alpha) for a chosen transport model. The continuum solver, the linear theory and the tests all
// call these, so they can never disagree.
//
// Units sigma = m = k_B = 1. Every coefficient scales with temperature as docs/physics.md says:
// eta, eta_b, kappa ~ sqrt(T), mu ~ T^{3/2}, zeta ~ n chi sqrt(T). That holds for all three
// models, which is why the solver can evaluate them once at T = 1 and rescale.

#include "granflow/physics/kinetic_theory.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace granflow::physics {

enum class TransportModel {
    elastic_enskog, // Enskog coefficients of alpha = 1 (2D Gass, 3D Enskog), cooling 2 gamma0 omega
    garzo_dufty,    // inelastic Enskog (Garzo & Dufty 1999): alpha-dependent, mu term, a2
    dilute,         // Boltzmann limit: chi = 1, collisional transfer dropped
};

inline TransportModel parse_transport_model(const std::string& name) {
    if (name == "elastic_enskog") return TransportModel::elastic_enskog;
    if (name == "garzo_dufty") return TransportModel::garzo_dufty;
    if (name == "dilute") return TransportModel::dilute;
    throw std::invalid_argument("unknown transport model '" + name +
                                "' (known: elastic_enskog, garzo_dufty, dilute)");
}

// continuum.contact_value: "henderson" (the fluid's: Henderson in 2D, Carnahan-Starling in 3D)
// or "torquato" (with its pole at random close packing); true for Torquato's.
inline bool parse_contact_value(const std::string& name) {
    if (name == "henderson") return false;
    if (name == "torquato") return true;
    throw std::invalid_argument("must be \"henderson\" (the fluid's, docs/physics.md) or "
                                "\"torquato\" (with a pole at random close packing)");
}
inline std::string contact_value_name(bool close_packing) {
    return close_packing ? "torquato" : "henderson";
}

// continuum.dense_viscosity: "enskog" or "measured" (measured_viscosity_factor below); true for
// the measured one.
inline bool parse_dense_viscosity(const std::string& name) {
    if (name == "enskog") return false;
    if (name == "measured") return true;
    throw std::invalid_argument("must be \"enskog\" or \"measured\" (Enskog's times the "
                                "particles' measured factor above phi = 0.5, docs/physics.md)");
}
inline std::string dense_viscosity_name(bool measured) {
    return measured ? "measured" : "enskog";
}

inline std::string to_string(TransportModel m) {
    switch (m) {
    case TransportModel::elastic_enskog:
        return "elastic_enskog";
    case TransportModel::garzo_dufty:
        return "garzo_dufty";
    case TransportModel::dilute:
        return "dilute";
    }
    return "?";
}

// continuum.dense_viscosity = "measured" (the 2D default): the shear viscosity of elastic hard
// disks measured by granflow's own particles, over the Enskog (Gass) value, as a function of phi.
// Measured from the decay of transverse velocity modes u_x = U sin(2 pi y/L) (U = 0.5 sqrt(T/m), k
// sigma = 0.06-0.12, 12-24 runs of N = 2500 per point and 4 of N = 10^4 at 0.70, `granflow
// viscosity` and docs/clustered_state.md): within 2 % of Enskog up to phi = 0.5, then 1.09 +- 0.03
// at 0.6, 1.34 +- 0.04 at 0.65, 1.94 +- 0.08 at 0.68 and 3.5 +- 0.1 at 0.70. Enskog's molecular
// chaos misses the caging of the dense liquid. Above 0.70 the disks enter the liquid-hexatic
// coexistence and the mode no longer decays as a viscous one (it overshoots zero), so no viscosity
// is measured there and the factor is held at its value at 0.70: the continuum's clusters
// (phi ~ 0.83) get the viscosity of the densest liquid, not that of a solid. Interpolated
// linearly in ln(factor) between the measured points; 1 below 0.5.
inline constexpr std::array<std::array<double, 2>, 5> kMeasuredViscosity2D{
    {{0.50, 1.0}, {0.60, 1.09}, {0.65, 1.34}, {0.68, 1.94}, {0.70, 3.5}}};
inline double measured_viscosity_factor(double phi) {
    const auto& t = kMeasuredViscosity2D;
    if (phi <= t.front()[0]) return 1.0;
    if (phi >= t.back()[0]) return t.back()[1];
    std::size_t i = 1;
    while (phi > t[i][0]) ++i;
    const double w = (phi - t[i - 1][0]) / (t[i][0] - t[i - 1][0]);
    return std::exp((1.0 - w) * std::log(t[i - 1][1]) + w * std::log(t[i][1]));
}

// continuum.noise = "granular" (2D): the variance of the particles' transverse-velocity noise in
// the homogeneous cooling state over the Landau-Lifshitz value at their own temperature and
// viscosity, r = D/D_LL (particle/hcs_noise.hpp, `granflow noise`, docs/physics.md section 4).
// Measured in stable boxes at k = 1.6 k_perp* (6 runs per point); r = 1 at alpha = 1 by
// equipartition. Rows alpha, columns phi = kStressNoisePhi; linear in both between the measured
// points, phi held at the table's ends.
inline constexpr std::array<double, 3> kStressNoisePhi{0.05, 0.245, 0.4};
inline constexpr std::array<std::array<double, 4>, 5> kStressNoise2D{{
    {0.8, 1.131, 1.015, 0.916},
    {0.9, 1.074, 1.018, 0.954},
    {0.95, 1.037, 1.014, 0.979},
    {0.975, 1.032, 1.023, 1.005},
    {1.0, 1.0, 1.0, 1.0},
}};
inline void check_stress_noise_range(double alpha) {
    if (!(alpha >= kStressNoise2D.front()[0] && alpha <= 1.0))
        throw std::invalid_argument("\"granular\" is measured for alpha in [" +
                                    std::to_string(kStressNoise2D.front()[0]) +
                                    ", 1], not at alpha = " + std::to_string(alpha));
}
// continuum.noise (and coupling.fluctuating_noise, dispersion --noise): "landau_lifshitz" or
// "granular"; true for the granular one, which is measured for disks in the table's alpha range.
inline bool parse_noise(const std::string& name, int d, double alpha) {
    if (name == "landau_lifshitz") return false;
    if (name != "granular")
        throw std::invalid_argument("must be \"landau_lifshitz\" or \"granular\" (the particles' "
                                    "measured stress noise, docs/physics.md)");
    if (d != 2) throw std::invalid_argument("\"granular\" is measured for disks (2D) only");
    check_stress_noise_range(alpha);
    return true;
}
inline double measured_stress_noise_ratio(double alpha, double phi) {
    const auto& t = kStressNoise2D;
    const auto& f = kStressNoisePhi;
    alpha = std::clamp(alpha, t.front()[0], 1.0);
    phi = std::clamp(phi, f.front(), f.back());
    std::size_t i = 1;
    while (i + 1 < t.size() && alpha > t[i][0]) ++i;
    std::size_t j = 1;
    while (j + 1 < f.size() && phi > f[j]) ++j;
    const double wa = (alpha - t[i - 1][0]) / (t[i][0] - t[i - 1][0]);
    const double wp = (phi - f[j - 1]) / (f[j] - f[j - 1]);
    auto row = [&](const std::array<double, 4>& r) { return (1 - wp) * r[j] + wp * r[j + 1]; };
    return (1 - wa) * row(t[i - 1]) + wa * row(t[i]);
}

struct TransportCoefficients {
    double eta;      // shear viscosity
    double eta_bulk; // bulk viscosity
    double kappa;    // thermal conductivity
    double mu;       // heat flux from density gradients, q = -kappa grad T - mu grad n
};

struct GasModel {
    int d = 2;
    double alpha = 1.0;
    TransportModel model = TransportModel::elastic_enskog;
    // Contact value: the fluid one of docs/physics.md (Henderson, Carnahan-Starling), or Torquato's
    // with its pole at random close packing (kinetic_theory.hpp), for clusters that pack.
    bool close_packing = false;
    // Shear viscosity: Enskog's (false) or Enskog's times the particles' measured factor
    // (measured_viscosity_factor; 2D only, continuum.dense_viscosity = "measured").
    bool measured_viscosity = false;

    bool dense() const { return model != TransportModel::dilute; }

    // chi(phi), and g_n = 1 + phi d ln chi / d phi.
    double chi(double phi) const {
        if (!dense()) return 1.0;
        return close_packing ? contact_value_torquato(d, phi) : contact_value(d, phi);
    }
    double dlnchi(double phi) const {
        if (!dense()) return 0.0;
        return close_packing ? contact_value_torquato_log_derivative(d, phi)
                             : contact_value_log_derivative(d, phi);
    }
    double g_n(double phi) const { return 1.0 + phi * dlnchi(phi); }

    // p* = p/(nT) = 1 + 2^{d-2} (1 + alpha) phi chi.
    double reduced_pressure(double phi) const {
        if (!dense()) return 1.0;
        return 1.0 + collisional_pressure_coefficient(d, alpha) * phi * chi(phi);
    }
    // C_n = d(n p*)/dn = p* + phi dp*/dphi = 1 + 2^{d-2}(1 + alpha) phi chi (1 + g_n).
    double compressibility(double phi) const {
        if (!dense()) return 1.0;
        return 1.0 + collisional_pressure_coefficient(d, alpha) * phi * chi(phi) * (1.0 + g_n(phi));
    }

    // Adiabatic sound speed squared in units of T/m: (dp/drho) at constant entropy, with the
    // internal energy (d/2) T per particle: C_n + (2/d) p*^2 (2 for the ideal gas in 2D).
    double sound_speed_squared(double phi) const {
        const double p = reduced_pressure(phi);
        return compressibility(phi) + (2.0 / d) * p * p;
    }

    // Enskog collision frequency with this model's chi (section 2).
    double collision_frequency(double n, double T) const {
        return collision_frequency_prefactor(d) * n * chi(volume_fraction(d, n)) * thermal_speed(T);
    }

    // zeta = 2 gamma0 omega at the Enskog level (elastic_enskog, dilute). Garzo-Dufty adds the
    // first Sonine correction of the HCS distribution, zeta = 2 gamma0 omega (1 + 3 a2/16), which
    // is their zeta* nu0 with zeta* = (d+2)/(4d) chi (1 - alpha^2)(1 + 3 a2/16), nu0 = n T/eta0.
    double cooling_rate(double n, double T) const {
        const double sonine =
            model == TransportModel::garzo_dufty ? sonine_cooling_factor(d, alpha) : 1.0;
        return 2.0 * gamma0(d, alpha) * collision_frequency(n, T) * sonine;
    }
    // -d ln T/d tau of this model's homogeneous state, per collision of its own clock (which
    // counts collision_frequency): zeta/omega. Not the particles' rate, hcs_decay_per_collision.
    double decay_per_collision() const {
        return cooling_rate(1.0, 1.0) / collision_frequency(1.0, 1.0);
    }

    // Dilute shear viscosity eta_0 and conductivity kappa_0 = d(d+2)/(2(d-1)) eta_0.
    double eta0(double T) const {
        return (d == 2 ? 0.5 : 5.0 / 16.0) * std::sqrt(T / std::numbers::pi);
    }

    // Garzo & Dufty, PRE 59, 5895 (1999), standard first Sonine approximation, d dimensions,
    // written with the van Noije-Ernst a2 (their c = 2 a2). Reduced coefficients are in units of
    // eta0, kappa0 and T kappa0/n, and every collision frequency in units of nu0 = n T/eta0:
    //   zeta*   = (d+2)/(4d) chi (1-a^2)(1 + 3a2/16)
    //   nu_eta* = 3/(4d) chi (1 - a + 2d/3)(1+a)(1 - a2/32)
    //   eta_k*  = [1 - 2^{d-2}/(d+2) (1+a)(1-3a) phi chi] / (nu_eta* - zeta*/2)
    //   eta_b*  = 2^{2d+1}/(pi(d+2)) phi^2 chi (1+a)(1 - a2/16)
    //   eta*    = eta_k* [1 + 2^{d-1}/(d+2) (1+a) phi chi] + d/(d+2) eta_b*
    //   nu_k*   = (1+a)/d chi [(d-1)/2 + 3(d+8)(1-a)/16 + (4 + 5d - 3(4-d)a) a2/512]
    //   kappa_k* = (d-1)/d [1 + 2a2 + 3 2^{d-3}/(d+2) phi chi (1+a)^2 (2a - 1 + a2(1+a))]
    //              / (nu_k* - 2 zeta*)
    //   kappa*  = kappa_k* [1 + 3 2^{d-2}/(d+2) (1+a) phi chi]
    //             + 2^{2d+1}(d-1)/((d+2)^2 pi) phi^2 chi (1+a)(1 + 7a2/16)
    //   mu_k*   = 2 [g_n zeta* kappa_k* + (d-1)/d a2 + 3 2^{d-2}(d-1)/(d(d+2)) phi chi (1+a)
    //              (1 + phi/2 dln chi/dphi)(a(a-1) + a2/6 (10 + 2d - 3a + 3a^2))] / (2 nu_k* - 3
    //              zeta*)
    //   mu*     = mu_k* [1 + 3 2^{d-2}/(d+2) (1+a) phi chi]
    // At alpha = 1 these are the elastic Enskog coefficients (2D Gass, 3D Enskog as quoted in
    // docs/physics.md; mu = 0), which is how elastic_enskog is evaluated;
    // tests/core/test_gas_model.cpp checks them against the published forms term by term. At d = 3
    // they are the 3D form of MFIX's GD_99 option, with phi d ln chi/d phi where that code has phi
    // d chi/d phi (the logarithmic derivative is what the Chapman-Enskog expansion produces). The
    // first-order cooling-rate term zeta_U div u is not included (see ARCHITECTURE.md, continuum
    // limits). The three Sonine denominators are chi times a function of alpha that stays positive
    // on (0, 1] in 2D and 3D (the tests scan it). The dilute model keeps only the kinetic parts at
    // alpha = 1 with chi = 1.
    //
    // Every chi-dependence is explicit, so one set of alpha-dependent constants serves every
    // point; with X = phi chi:
    //   eta*   = (1 - e1 X)(1 + e2 X)/(e3 chi) + e4 phi X,       eta_b* = b1 phi X
    //   kappa* = (k0 + k1 X)(1 + k2 X)/(k3 chi) + k4 phi X
    //   mu*    = [g_n z2 (k0 + k1 X)/k3 + m0 + m1 X (1 + phi/2 dln chi/dphi)] (1 + k2 X)/(m2 chi)
    struct TransportConstants {
        double e1, e2, e3, e4, b1, k0, k1, k2, k3, k4, z2, m0, m1, m2;
        bool mu = false;
    };
    TransportConstants transport_constants() const {
        const bool gd = model == TransportModel::garzo_dufty;
        const double dd = d, a = gd ? alpha : 1.0, a2 = gd ? sonine_a2(d, alpha) : 0.0;
        const double pi = std::numbers::pi, p2 = d == 2 ? 1.0 : 2.0; // 2^{d-2}
        const double z = (dd + 2) / (4 * dd) * (1 - a * a) * (1 + 3 * a2 / 16);
        const double nu_eta = 3 / (4 * dd) * (1 - a + 2 * dd / 3) * (1 + a) * (1 - a2 / 32);
        const double nu_k = (1 + a) / dd *
                            ((dd - 1) / 2 + 3 * (dd + 8) * (1 - a) / 16 +
                             (4 + 5 * dd - 3 * (4 - dd) * a) * a2 / 512);
        const double c = dense() ? 1.0 : 0.0; // collisional transfer on or off
        TransportConstants t;
        t.e1 = c * p2 / (dd + 2) * (1 + a) * (1 - 3 * a);
        t.e2 = c * 2 * p2 / (dd + 2) * (1 + a);
        t.e3 = nu_eta - z / 2;
        t.b1 = c * 32 * p2 * p2 / (pi * (dd + 2)) * (1 + a) * (1 - a2 / 16);
        t.e4 = dd / (dd + 2) * t.b1;
        t.k0 = (dd - 1) / dd * (1 + 2 * a2);
        t.k1 = c * (dd - 1) / dd * 1.5 * p2 / (dd + 2) * (1 + a) * (1 + a) *
               (2 * a - 1 + a2 * (1 + a));
        t.k2 = c * 3 * p2 / (dd + 2) * (1 + a);
        t.k3 = nu_k - 2 * z;
        t.k4 =
            c * 32 * p2 * p2 * (dd - 1) / ((dd + 2) * (dd + 2) * pi) * (1 + a) * (1 + 7 * a2 / 16);
        t.z2 = 2 * z;
        t.m0 = 2 * (dd - 1) / dd * a2;
        t.m1 = 2 * c * 3 * p2 * (dd - 1) / (dd * (dd + 2)) * (1 + a) *
               (a * (a - 1) + a2 / 6 * (10 + 2 * dd - 3 * a + 3 * a * a));
        t.m2 = 2 * nu_k - 3 * z;
        t.mu = gd;
        return t;
    }

    // Coefficients at one point from the constants, chi and (for mu) d ln chi/d phi, at T = 1.
    // Scale eta, eta_b, kappa by sqrt(T) and mu by T^{3/2}.
    TransportCoefficients transport_at(const TransportConstants& t, double phi, double x,
                                       double inv_x, double dlnchi) const {
        const double e0 = eta0(1.0), k0 = d * (d + 2.0) / (2.0 * (d - 1.0)) * e0;
        const double X = phi * x;
        double eta = (1 - t.e1 * X) * (1 + t.e2 * X) * inv_x / t.e3 + t.e4 * phi * X;
        if (measured_viscosity && phi > kMeasuredViscosity2D.front()[0])
            eta *= measured_viscosity_factor(phi);
        const double kappa_k = (t.k0 + t.k1 * X) * inv_x / t.k3;
        const double transfer = 1 + t.k2 * X;
        const double kappa = kappa_k * transfer + t.k4 * phi * X;
        double mu = 0.0;
        if (t.mu)
            mu = ((1 + phi * dlnchi) * t.z2 * x * kappa_k + t.m0 +
                  t.m1 * X * (1 + 0.5 * phi * dlnchi)) *
                 transfer * inv_x / t.m2 / number_density(d, phi);
        return {e0 * eta, e0 * t.b1 * phi * X, k0 * kappa, k0 * mu};
    }

    TransportCoefficients transport(double n, double T) const {
        const double phi = volume_fraction(d, n), x = chi(phi);
        const auto tc = transport_at(transport_constants(), phi, x, 1.0 / x, dlnchi(phi));
        const double s = std::sqrt(T);
        return {tc.eta * s, tc.eta_bulk * s, tc.kappa * s, tc.mu * T * s};
    }

    // The solver's inner loop, a block at a time: for phi[0..n) the contact value, p* and the
    // transport coefficients at T = 1. The branches are outside the loops, which the compiler
    // vectorises; chi and 1/chi come from one division.
    struct LocalBlock {
        double *chi, *p_star, *eta, *eta_bulk, *kappa, *mu;
    };
    void local_block(const TransportConstants& t, const double* phi, std::size_t n,
                     const LocalBlock& out) const {
        const double pc = collisional_pressure_coefficient(d, alpha);
        // chi = q/r with q = 1 - c1 phi and r = (1 - phi)^2 (1 - c3 phi), the form of
        // physics::contact_value (kinetic_theory.hpp).
        const auto form = contact_value_form(d);
        const double c1 = form.q1 / form.q0, c3 = form.c3, q1 = form.q1, q0 = form.q0, r1 = form.r1;
        const bool is_dense = dense(), want_mu = t.mu;
        const bool packing = is_dense && close_packing;
        const double pf = torquato_freezing(d), pcp = torquato_close_packing(d);
        const double chi_f = contact_value(d, pf);
#pragma GCC ivdep
        for (std::size_t i = 0; i < n; ++i) {
            const double f = phi[i];
            const double q = 1.0 - c1 * f, r = (1.0 - f) * (1.0 - f) * (1.0 - c3 * f);
            const double inv_qr = 1.0 / (q * r);
            double x = is_dense ? q * q * inv_qr : 1.0;
            double inv_x = is_dense ? r * r * inv_qr : 1.0;
            // d ln chi/d phi = -q1/(q0 - q1 phi) + r1/(1 - phi), only where mu needs it.
            double dlnchi = want_mu ? -q1 / (q0 - q1 * f) + r1 / (1.0 - f) : 0.0;
            if (packing && f > pf) { // Torquato's branch: chi_f (pc - pf)/(pc - phi)
                const double gap = std::max(pcp - f, 1e-6 * pcp);
                x = chi_f * (pcp - pf) / gap;
                inv_x = gap / (chi_f * (pcp - pf));
                dlnchi = want_mu ? 1.0 / gap : 0.0;
            }
            const auto tc = transport_at(t, f, x, inv_x, dlnchi);
            out.chi[i] = x;
            out.p_star[i] = is_dense ? 1.0 + pc * f * x : 1.0;
            out.eta[i] = tc.eta;
            out.eta_bulk[i] = tc.eta_bulk;
            out.kappa[i] = tc.kappa;
            out.mu[i] = tc.mu;
        }
    }
};

} // namespace granflow::physics
