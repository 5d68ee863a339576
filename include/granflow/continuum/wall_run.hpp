#pragma once
// A continuum scene with walls ([boundary] kind = channel or box; 2D) end to end: build
// WallHydrodynamics from the configuration (config.hpp), start from the walls' rest state
// (optionally perturbed, initial_fields.hpp), integrate to run.tau_end (run_loop.hpp) and write
// DIR/continuum.h5 (fields on the collocation points, channel profiles, series),
// DIR/continuum.xdmf and DIR/summary.json.

#include "granflow/continuum/config.hpp"

#include <filesystem>
#include <string>

namespace granflow::continuum {

std::string run_wall_continuum(const WallContinuumConfig& config,
                               const std::filesystem::path& out_dir, bool progress);

} // namespace granflow::continuum
