#pragma once
// Ensembles: run.realisations = R runs the scene R times with seeds seed, seed + 1, ... as
// separate granflow processes, run.parallel at a time (default: the machine's cores), into
// OUT/r000, OUT/r001, ...; then averages the frame analysis over the realisations with
// standard errors: OUT/ensemble_<particles|continuum>.csv (E/E(0), E over Haff, xi, shear
// indicator, density contrast, flow fraction), ..._spectra.csv (S_perp, S_nn), ..._correlations.csv
// (G_perp, G_nn), and OUT/summary.json.

#include <filesystem>
#include <string>
#include <vector>

namespace granflow {

struct EnsembleRequest {
    std::string scene_path;
    std::vector<std::string> overrides; // the caller's --set, passed on to every realisation
    std::filesystem::path out;
    std::string kind; // particles, continuum or coupled
    long realisations = 1;
    long parallel = 1;
    std::uint64_t seed = 1;
    bool progress = true;
};

// Returns the summary text; throws if any realisation failed (naming it).
std::string run_ensemble(const EnsembleRequest& request);

} // namespace granflow
