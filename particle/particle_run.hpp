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
    WallConfig walls;            // [boundary]; engine.walls and engine.wall_temperature follow it
    EngineOptions engine;
    ObservableConfig observables;
    // Walls 0 .. wall_count() - 1 exist (2k and 2k + 1 on each axis k with walls).
    int wall_count() const {
        return 2 * (static_cast<int>(walls.axes[0]) + static_cast<int>(walls.axes[1]) +
                    static_cast<int>(walls.axes[2]));
    }
};

// Reads and validates (InputError naming the key on bad input). Does not call scene.finish().
ParticleConfig read_particle_config(const Scene& scene);

// The coarse-grained field frames (n, g, e, T) of `frames` frames on a grid^d grid must fit in
// memory (at most 8 GiB): InputError on `key` otherwise.
void check_field_frame_memory(const Scene& scene, const std::string& key, int dimension, int grid,
                              std::size_t frames);

struct RunOptions {
    std::filesystem::path out_dir;
    bool progress = true;
};

// Runs the scene; returns the summary (also written to summary.json).
std::string run_particles(const Scene& scene, const ParticleConfig& config,
                          const RunOptions& options);

} // namespace granflow::particle
