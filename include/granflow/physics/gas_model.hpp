#pragma once
// The constitutive model of the granular fluid in one place (physics.md section 4): equation of
// state, contact value, cooling rate and transport coefficients, as plain functions of
// (phi, T, alpha) for a chosen transport model. The continuum solver, the linear theory and the
// tests all call these, so they can never disagree.
//
// Units sigma = m = k_B = 1. Every coefficient scales with temperature as physics.md says:
// eta, eta_b, kappa ~ sqrt(T), mu ~ T^{3/2}, zeta ~ n chi sqrt(T).

#include "granflow/physics/kinetic_theory.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace granflow::physics {

enum class TransportModel {
    elastic_enskog, // Enskog coefficients of alpha = 1 (2D Gass, 3D Enskog), cooling 2 gamma0 omega
    dilute,         // Boltzmann limit: chi = 1, collisional transfer dropped
};

inline TransportModel parse_transport_model(const std::string& name) {
    if (name == "elastic_enskog") return TransportModel::elastic_enskog;
    if (name == "dilute") return TransportModel::dilute;
    throw std::invalid_argument("unknown transport model '" + name +
                                "' (known: elastic_enskog, dilute)");
}

inline std::string to_string(TransportModel m) {
    return m == TransportModel::elastic_enskog ? "elastic_enskog" : "dilute";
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

    // zeta = 2 gamma0 omega (Enskog level; no Sonine correction in these two models).
    double cooling_rate(double n, double T) const {
        return 2.0 * gamma0(d, alpha) * collision_frequency(n, T);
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
};

} // namespace granflow::physics
