#pragma once
// granflow analyze: the frame analysis (analysis/frame_analysis.hpp) of every chosen frame of a
// particles.h5 or continuum.h5, written to HDF5 and CSV, and with --json printed as one object.

#include <string>
#include <vector>

namespace granflow {

struct AnalyzeOptions {
    std::string file;
    std::vector<double> taus;     // frames nearest to these tau (empty: every frame)
    double bin = 0.0;             // correlation bin width in sigma (0: the grid spacing)
    double dense_threshold = 2.0; // dense cells: n above this multiple of the mean
    std::string out_dir;          // default: <file's directory>/analysis_<file stem>
    bool json = false;
    bool quiet = false;
};

// Throws InputError on bad options or an unreadable file.
int run_analyze(const AnalyzeOptions& options);

} // namespace granflow
