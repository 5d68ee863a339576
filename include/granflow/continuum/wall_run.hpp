#pragma once
// A continuum scene with walls ([boundary] kind = channel or box; 2D) end to end: read the
// scene, build WallHydrodynamics, start from the walls' rest state (optionally perturbed),
// integrate to run.tau_end and write DIR/continuum.h5 (fields on the collocation points,
// channel profiles, series) and DIR/summary.json.

#include "granflow/continuum/time_integrator.hpp"
#include "granflow/continuum/wall_hydrodynamics.hpp"
#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace granflow::continuum {

struct WallContinuumConfig {
    SystemConfig system;
    double tau_end = 0.0;
    WallHydroOptions hydro;
    IntegratorConfig integrator;
    // continuum.initial: "rest" (the walls' rest state), "mode" (one wall-compatible mode of
    // `field` with mode numbers `wavevector`: m pi x/L across walls, 2 pi m y/L along) or
    // "noise" (random low modes of every field, amplitude relative, from system.seed).
    std::string initial = "rest";
    double amplitude = 1e-3;
    std::string field = "uy";
    std::vector<int> wavevector{1, 0};
    std::vector<double> fields_tau;
    double series_dtau = 1.0;
    double max_energy_error = 0.1;
};

// True when the scene's [boundary] has walls (then the continuum is this solver).
bool has_walls(const Scene& scene);
WallContinuumConfig read_wall_continuum_config(const Scene& scene);
std::string run_wall_continuum(const Scene& scene, const WallContinuumConfig& config,
                               const std::filesystem::path& out_dir, bool progress);

} // namespace granflow::continuum
