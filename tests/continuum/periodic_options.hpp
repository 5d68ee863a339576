#pragma once
// The periodic solver's test box (2D, alpha = 0.9, phi = 0.25, L = 100 sigma on 16^2, Enskog's
// transport), shared by the TC-model, cluster-closure and filter-energy tests.

#include "granflow/continuum/hydrodynamics.hpp"

namespace granflow::continuum::test_setup {

inline HydroOptions periodic_box() {
    HydroOptions o;
    o.model = physics::GasModel{2, 0.9, physics::TransportModel::elastic_enskog};
    o.phi0 = 0.25;
    o.L = 100.0;
    o.grid = 16;
    return o;
}

} // namespace granflow::continuum::test_setup
