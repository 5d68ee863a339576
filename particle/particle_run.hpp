#pragma once
// A particle scene, end to end: read the [particles] and [observables] sections, prepare the
// elastic equilibrium state, switch alpha on at t = 0, run to tau_end measuring only what the
// scene asks for, and write DIR/particles.h5 (H5MD) and DIR/summary.json.

#include "engine.hpp"

#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace granflow::particle {

struct ObservableConfig {
    double series_dtau = 1.0;
    std::vector<double> histogram_tau;
    int histogram_bins = 100;
    double histogram_range = 5.0;
    std::vector<double> fields_tau;
    int fields_grid = 32;
    std::string fields_kernel = "bin";
    std::vector<double> snapshot_tau;
};

struct ParticleConfig {
    SystemConfig system;
    double tau_end = 0.0;
    double equilibration = 10.0; // collisions per particle at alpha = 1 before t = 0
    EngineOptions engine;
    ObservableConfig observables;
};

// Reads and validates (InputError naming the key on bad input). Does not call scene.finish().
ParticleConfig read_particle_config(const Scene& scene);

struct RunOptions {
    std::filesystem::path out_dir;
    bool progress = true;
};

// Runs the scene; returns the summary (also written to summary.json).
std::string run_particles(const Scene& scene, const ParticleConfig& config,
                          const RunOptions& options);

} // namespace granflow::particle
