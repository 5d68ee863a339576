#pragma once
// The granflow program running itself as a child process, for ensembles and tradeoff sweeps:
// each child is a complete `granflow run`, isolated from the others (HDF5 and FFTW planning
// are not thread-safe in one process), and the kernel reports its peak memory.

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace granflow {

// Starts `granflow run SCENE --out OUT --quiet --set S...`; returns its pid.
pid_t start_run(const std::string& scene, const std::filesystem::path& out,
                const std::vector<std::string>& sets);

struct ChildExit {
    pid_t pid = -1;       // -1: no child was left to wait for
    int code = 0;         // exit code, 128 + signal when killed
    double peak_mb = 0.0; // peak resident memory
};
// Waits for `pid` (-1: whichever child ends first).
ChildExit wait_child(pid_t pid = -1);

} // namespace granflow
