#pragma once
// The wall-bounded solver's test channel (walls at x = 0 and L = 60, periodic along y,
// phi = 0.25), shared by the wall and the TC-model tests.

#include "granflow/continuum/wall_hydrodynamics.hpp"

namespace granflow::continuum::test_setup {

inline WallHydroOptions channel(double alpha, double T_wall, bool slip = false) {
    WallHydroOptions o;
    o.model = physics::GasModel{2, alpha, physics::TransportModel::elastic_enskog};
    o.phi0 = 0.25;
    o.L = 60.0;
    o.grid = {24, 8};
    o.walls.kind = "channel";
    o.walls.axes = {true, false, false};
    o.walls.temperature = {T_wall, T_wall, 0, 0, 0, 0};
    o.walls.slip = slip;
    return o;
}

} // namespace granflow::continuum::test_setup
