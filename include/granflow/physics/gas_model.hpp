#pragma once
// The constitutive model of the granular fluid in one place (physics.md section 4): equation of
// state, contact value, cooling rate and transport coefficients, as plain functions of
// (phi, T, alpha) for a chosen transport model. The continuum solver, the linear theory and the
// tests all call these, so they can never disagree.
//
// Units sigma = m = k_B = 1. Every coefficient scales with temperature as physics.md says:
// eta, eta_b, kappa ~ sqrt(T), mu ~ T^{3/2}, zeta ~ n chi sqrt(T). That holds for all three
// models, which is why the solver can evaluate them once at T = 1 and rescale.

#include "granflow/physics/kinetic_theory.hpp"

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

    bool dense() const { return model != TransportModel::dilute; }

    // chi(phi), and g_n = 1 + phi d ln chi / d phi.
    double chi(double phi) const { return dense() ? contact_value(d, phi) : 1.0; }
    double g_n(double phi) const {
        return dense() ? 1.0 + phi * contact_value_log_derivative(d, phi) : 1.0;
    }

    // p* = p/(nT) = 1 + 2^{d-2} (1 + alpha) phi chi.
    double reduced_pressure(double phi) const {
        if (!dense()) return 1.0;
        return physics::reduced_pressure(d, phi, alpha);
    }
    // C_n = d(n p*)/dn = p* + phi dp*/dphi = 1 + 2^{d-2}(1 + alpha) phi chi (1 + g_n).
    double compressibility(double phi) const {
        if (!dense()) return 1.0;
        return 1.0 + collisional_pressure_coefficient(d, alpha) * phi * chi(phi) * (1.0 + g_n(phi));
    }

    // Enskog collision frequency with this model's chi (section 2).
    double collision_frequency(double n, double T) const {
        const double geometric =
            d == 2 ? std::sqrt(2.0 * std::numbers::pi) : 2.0 * std::sqrt(2.0 * std::numbers::pi);
        return geometric * n * chi(volume_fraction(d, n)) * thermal_speed(T);
    }

    // zeta = 2 gamma0 omega at the Enskog level (elastic_enskog, dilute). Garzo-Dufty adds the
    // first Sonine correction of the HCS distribution, zeta = 2 gamma0 omega (1 + 3 a2/16), which
    // is their zeta* nu0 with zeta* = (d+2)/(4d) chi (1 - alpha^2)(1 + 3 a2/16), nu0 = n T/eta0.
    double cooling_rate(double n, double T) const {
        const double sonine =
            model == TransportModel::garzo_dufty ? 1.0 + 3.0 * sonine_a2(d, alpha) / 16.0 : 1.0;
        return 2.0 * gamma0(d, alpha) * collision_frequency(n, T) * sonine;
    }

    // Everything the hydrodynamic fluxes need at one point, at T = 1 (scale eta, eta_b, kappa by
    // sqrt(T) and mu by T^{3/2}), with chi evaluated once: the solver's inner loop.
    struct Local {
        double chi, p_star;
        TransportCoefficients transport;
    };
    Local local(double phi) const {
        Local l;
        l.chi = chi(phi);
        l.p_star = dense() ? 1.0 + collisional_pressure_coefficient(d, alpha) * phi * l.chi : 1.0;
        l.transport = transport_from_chi(phi, l.chi, 1.0);
        return l;
    }

    // Dilute shear viscosity eta_0 and conductivity kappa_0 = d(d+2)/(2(d-1)) eta_0.
    double eta0(double T) const {
        return (d == 2 ? 0.5 : 5.0 / 16.0) * std::sqrt(T / std::numbers::pi);
    }

    // Elastic Enskog in d dimensions; at d = 2 these are Gass's forms and at d = 3 Enskog's as
    // quoted in physics.md (tests/core/test_gas_model.cpp checks both term by term):
    //   eta_b = eta0 2^{2d+2} phi^2 chi / (pi (d+2))            (2D: 16/pi, 3D: 256/(5 pi))
    //   eta   = eta0 [(1 + 2^d phi chi/(d+2))^2/chi + d/(d+2) eta_b/eta0]
    //   kappa = kappa0 [(1 + 3 2^{d-1} phi chi/(d+2))^2/chi + 2^{2d+2}(d-1) phi^2 chi/((d+2)^2 pi)]
    // The bulk-viscosity prefactor 16/pi in 2D is the one consistent with Gass's shear
    // viscosity, whose (1 + 8/pi) phi^2 chi term is 2/4 of it; 8/pi would break that.
    TransportCoefficients transport(double n, double T) const {
        const double phi = volume_fraction(d, n);
        return transport_from_chi(phi, chi(phi), T);
    }

    TransportCoefficients transport_from_chi(double phi, double x, double T) const {
        const double e0 = eta0(T);
        const double k0 = d * (d + 2.0) / (2.0 * (d - 1.0)) * e0;
        if (!dense()) return {e0, 0.0, k0, 0.0};
        if (model == TransportModel::garzo_dufty) return garzo_dufty(phi, x, T);
        const double dd = static_cast<double>(d);
        const double two_d = d == 2 ? 4.0 : 8.0;
        const double bulk = two_d * two_d * 4.0 * phi * phi * x / (std::numbers::pi * (dd + 2.0));
        const double s = 1.0 + two_d * phi * x / (dd + 2.0);
        const double h = 1.0 + 1.5 * two_d * phi * x / (dd + 2.0);
        const double eta = e0 * (s * s / x + dd / (dd + 2.0) * bulk);
        const double kappa = k0 * (h * h / x + two_d * two_d * 4.0 * (dd - 1.0) * phi * phi * x /
                                                   ((dd + 2.0) * (dd + 2.0) * std::numbers::pi));
        return {eta, e0 * bulk, kappa, 0.0};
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
    // At alpha = 1 these reduce term by term to elastic_enskog (mu = 0); at d = 3 to the 3D form
    // of MFIX's GD_99 option, with phi d ln chi/d phi where that code has phi d chi/d phi (the
    // logarithmic derivative is what the Chapman-Enskog expansion produces). The first-order
    // cooling-rate term zeta_U div u is not included (see ARCHITECTURE.md, continuum limits).
    // The three Sonine denominators are chi times a function of alpha that stays positive on
    // (0, 1] in 2D and 3D (tests/core/test_gas_model.cpp scans it).
    TransportCoefficients garzo_dufty(double phi, double x, double T) const {
        const double dd = d, a = alpha, a2 = sonine_a2(d, alpha), pi = std::numbers::pi;
        const double p2 = d == 2 ? 1.0 : 2.0; // 2^{d-2}
        const double e0 = eta0(T), k0 = dd * (dd + 2.0) / (2.0 * (dd - 1.0)) * e0;
        const double zeta = (dd + 2.0) / (4.0 * dd) * x * (1 - a * a) * (1 + 3 * a2 / 16);
        const double nu_eta =
            3.0 / (4.0 * dd) * x * (1 - a + 2.0 * dd / 3.0) * (1 + a) * (1 - a2 / 32);
        const double eta_k =
            (1 - p2 / (dd + 2) * (1 + a) * (1 - 3 * a) * phi * x) / (nu_eta - zeta / 2);
        const double eta_b =
            32 * p2 * p2 / (pi * (dd + 2)) * phi * phi * x * (1 + a) * (1 - a2 / 16);
        const double eta =
            eta_k * (1 + 2 * p2 / (dd + 2) * (1 + a) * phi * x) + dd / (dd + 2) * eta_b;
        const double nu_k = (1 + a) / dd * x *
                            ((dd - 1) / 2 + 3 * (dd + 8) * (1 - a) / 16 +
                             (4 + 5 * dd - 3 * (4 - dd) * a) * a2 / 512);
        const double kappa_k =
            (dd - 1) / dd *
            (1 + 2 * a2 +
             1.5 * p2 / (dd + 2) * phi * x * (1 + a) * (1 + a) * (2 * a - 1 + a2 * (1 + a))) /
            (nu_k - 2 * zeta);
        const double transfer = 1 + 3 * p2 / (dd + 2) * (1 + a) * phi * x;
        const double kappa = kappa_k * transfer + 32 * p2 * p2 * (dd - 1) /
                                                      ((dd + 2) * (dd + 2) * pi) * phi * phi * x *
                                                      (1 + a) * (1 + 7 * a2 / 16);
        const double dlnchi = contact_value_log_derivative(d, phi);
        const double mu_k =
            2 *
            ((1 + phi * dlnchi) * zeta * kappa_k + (dd - 1) / dd * a2 +
             3 * p2 * (dd - 1) / (dd * (dd + 2)) * phi * x * (1 + a) * (1 + 0.5 * phi * dlnchi) *
                 (a * (a - 1) + a2 / 6 * (10 + 2 * dd - 3 * a + 3 * a * a))) /
            (2 * nu_k - 3 * zeta);
        const double n = number_density(d, phi);
        return {e0 * eta, e0 * eta_b, k0 * kappa, T * k0 / n * mu_k * transfer};
    }
};

} // namespace granflow::physics
