#pragma once
// A continuum scene end to end: read [continuum] and [observables], build the HCS-scaled
// hydrodynamics, set the initial fields, integrate to run.tau_end (collision clock) and write
// DIR/continuum.h5 (fields, series, restart state), DIR/continuum.xdmf and DIR/summary.json.

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/time_integrator.hpp"
#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace granflow::continuum {

struct InitialCondition {
    std::string kind = "noise"; // "noise" (equilibrium statistics), "mode", "hcs", "file"
    double amplitude = 1.0;     // noise: multiple of the equilibrium standard deviations
    std::string field = "uy";   // mode: n, ux, uy, uz, T
    std::vector<int> wavevector{1, 0};
    double smoothing = 0.0;  // noise, file: Gaussian smoothing length in sigma (0: none)
    std::string path;        // file: particles.h5 (coarse-grained fields) or continuum.h5
    std::int64_t frame = -1; // file: frame index (-1: the last)
};

struct ContinuumConfig {
    SystemConfig system;
    double tau_end = 0.0;
    HydroOptions hydro;
    IntegratorConfig integrator;
    InitialCondition initial;
    std::vector<double> fields_tau;
    double series_dtau = 1.0;
    double max_energy_error = 0.1; // stop when the energy balance is broken by more
};

ContinuumConfig read_continuum_config(const Scene& scene);
std::string run_continuum(const Scene& scene, const ContinuumConfig& config,
                          const std::filesystem::path& out_dir, bool progress);

} // namespace granflow::continuum
