#pragma once

#include <optional>
#include <string>

namespace granflow {

struct DispersionOptions {
    int dimension = 2;
    double phi = 0.0;
    double alpha = 0.0;
    std::optional<double> L;
    std::string transport = "elastic_enskog";
    bool json = false;
    bool plot = true;
    bool quiet = false;
    std::string out_dir = "out/dispersion";
};

// Throws InputError on bad options.
int run_dispersion(const DispersionOptions& options);

} // namespace granflow
