#pragma once
// A periodic continuum scene end to end: build the HCS-scaled hydrodynamics from the
// configuration (config.hpp), set the initial fields (initial_fields.hpp), integrate to
// run.tau_end on the collision clock (run_loop.hpp) and write DIR/continuum.h5 (fields, spectra,
// series, the restart state of every frame), DIR/continuum.xdmf and DIR/summary.json.

#include "granflow/continuum/config.hpp"

#include <filesystem>
#include <string>

namespace granflow::continuum {

// Returns the summary (JSON text). A run that stops early writes what it has and throws
// std::runtime_error with its one-line message; bad input throws InputError.
std::string run_continuum(const ContinuumConfig& config, const std::filesystem::path& out_dir,
                          bool progress);

} // namespace granflow::continuum
