#pragma once
// A coupled scene (run.kind = "coupled"): the particles run from the HCS to tau_end and
// coarse-grain their fields at coupling.tau_0 onto the continuum grid; the continuum starts
// there (mass, momentum and energy carried over exactly, noise below the smoothing length
// removed) and runs to tau_end; `granflow compare` then puts the two side by side.
//   OUT/particles/, OUT/continuum/, OUT/compare/ (report.md, plots), OUT/summary.json

#include "granflow/scene.hpp"

#include <filesystem>
#include <string>

namespace granflow {

// Reads the whole scene (and calls finish), runs both, compares; returns the summary text.
// validate_only: stop after reading (bad input throws InputError as usual).
std::string run_coupled(const Scene& scene, const std::filesystem::path& out, bool progress,
                        bool validate_only = false);

} // namespace granflow
