#pragma once
// granflow tradeoff: the speed-accuracy trade of one scene. Runs it once per setting (each a
// separate granflow process, timed, its peak memory from the kernel), analyses every output
// with the frame analysis and measures its error against a reference: the finest continuum
// setting for continuum scenes, the largest particle ensemble for particle scenes, the
// particles of the same run for coupled scenes. Per statistic (E, xi, density contrast,
// S_perp) it reports the coarsest cell at which the statistic has converged; the Pareto front
// is taken over the wall time and the errors of the statistics the reference resolves
// (converged ones). Prints a table, writes tradeoff.csv and tradeoff.png (error against cost,
// Pareto front marked).

#include <filesystem>
#include <string>
#include <vector>

namespace granflow {

struct TradeoffOptions {
    std::string scene;
    std::vector<std::string> overrides;   // --set, for every setting
    std::string out_dir;                  // default out/tradeoff_<scene>
    std::vector<int> grids;               // continuum.grid values (default: the scene's /2, x1, x2)
    std::vector<double> rtols;            // continuum.rtol values (default 1e-4, 1e-6)
    std::vector<std::string> integrators; // default: the scene's
    std::vector<double> filters;          // continuum.filter_order values (default: the scene's)
    std::vector<int> realisations;        // particle ensembles (default 1, 2, 4)
    // A statistic has converged at a cell size when that grid and every finer one of the same
    // settings are within this relative error of the reference (tradeoff_command.cpp).
    double tolerance = 0.1;
    bool plot = true;
    bool quiet = false;
};

// Returns the table; throws InputError on a bad scene or options.
std::string run_tradeoff(const TradeoffOptions& options);

} // namespace granflow
