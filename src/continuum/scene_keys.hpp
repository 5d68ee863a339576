#pragma once
// The [continuum] keys the periodic and the wall-bounded drivers share: the gas model, the
// switches of the equations, the integrator's tolerances.

#include "granflow/continuum/time_integrator.hpp"
#include "granflow/physics/gas_model.hpp"
#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <stdexcept>
#include <string>

namespace granflow::continuum {

// continuum.transport and continuum.contact_value for the system's d and alpha.
inline physics::GasModel read_gas_model(const Scene& scene, const SystemConfig& system) {
    physics::GasModel m;
    m.d = system.dimension;
    m.alpha = system.alpha;
    try {
        m.model = physics::parse_transport_model(
            scene.get_string("continuum.transport", "elastic_enskog"));
    } catch (const std::invalid_argument& e) {
        scene.fail("continuum.transport", e.what());
    }
    const std::string chi = scene.get_string("continuum.contact_value", "henderson");
    if (chi != "henderson" && chi != "torquato")
        scene.fail("continuum.contact_value", "must be \"henderson\" (the fluid's, physics.md) or "
                                              "\"torquato\" (with a pole at random close packing)");
    m.close_packing = chi == "torquato";
    return m;
}

struct EquationSwitches {
    double filter_order = 36.0;
    double tc = 0.0; // TC model, in mean free times at the current temperature (0: off)
    bool mu_term = true, viscous_heating = true, cooling = true, energy_equation = true;
};

// Into HydroOptions or WallHydroOptions (the same switch members).
template <class Options>
void set_switches(const EquationSwitches& s, Options& h) {
    h.filter_order = s.filter_order;
    h.tc = s.tc;
    h.mu_term = s.mu_term;
    h.viscous_heating = s.viscous_heating;
    h.cooling = s.cooling;
    h.energy_equation = s.energy_equation;
}

inline EquationSwitches read_switches(const Scene& scene) {
    EquationSwitches s;
    s.filter_order = scene.get_double("continuum.filter_order", 36.0);
    if (!(s.filter_order >= 0)) scene.fail("continuum.filter_order", "must be >= 0 (0: no filter)");
    s.tc = scene.get_double("continuum.tc", 0.0);
    if (!(s.tc >= 0))
        scene.fail("continuum.tc", "TC duration must be >= 0 (mean free times; 0: off)");
    s.mu_term = scene.get_bool("continuum.mu_term", true);
    s.viscous_heating = scene.get_bool("continuum.viscous_heating", true);
    s.cooling = scene.get_bool("continuum.cooling", true);
    s.energy_equation = scene.get_bool("continuum.energy_equation", true);
    return s;
}

// continuum.rtol, continuum.atol; a step below 1e-12 is a failure (a collapsing step size).
inline void read_tolerances(const Scene& scene, IntegratorConfig& in) {
    in.rtol = scene.get_double("continuum.rtol", 1e-6);
    in.atol = scene.get_double("continuum.atol", 1e-9);
    if (!(in.rtol > 0)) scene.fail("continuum.rtol", "must be positive");
    if (!(in.atol > 0)) scene.fail("continuum.atol", "must be positive");
    in.min_step = 1e-12;
}

} // namespace granflow::continuum
