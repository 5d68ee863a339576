#pragma once
// What the CLI tests share: running the granflow program, its exit code and stderr, scratch
// directories of their own, scene files and summaries.

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <stdlib.h>
#include <sys/wait.h>

namespace granflow_test {

namespace fs = std::filesystem;

struct Result {
    int code;
    std::string err;
};

// The scratch directories of this test process, removed when it exits (unless
// GRANFLOW_KEEP_TEST_OUTPUT is set, to look at them).
struct ScratchDirectories {
    std::vector<fs::path> made;
    ~ScratchDirectories() {
        if (std::getenv("GRANFLOW_KEEP_TEST_OUTPUT")) return;
        std::error_code ec;
        for (const auto& p : made) fs::remove_all(p, ec);
    }
};
inline ScratchDirectories scratch_directories;

// A new, empty directory of its own (mkdtemp): two test runs on one machine never share one.
inline fs::path scratch(const std::string& name) {
    std::string pattern = (fs::temp_directory_path() / ("granflow_" + name + "_XXXXXX")).string();
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed for " + pattern);
    scratch_directories.made.emplace_back(pattern);
    return pattern;
}

inline Result run(const std::string& args, const fs::path& dir) {
    const auto err = dir / "stderr.txt";
    const std::string cmd =
        std::string(GRANFLOW_EXE) + " " + args + " --quiet 2> " + err.string() + " > /dev/null";
    const int status = std::system(cmd.c_str());
    std::ifstream in(err);
    std::stringstream ss;
    ss << in.rdbuf();
    return {WEXITSTATUS(status), ss.str()};
}

// Runs granflow and returns what it printed on stdout (for --json).
inline std::string run_stdout(const std::string& args, const fs::path& dir) {
    const auto out = dir / "stdout.txt";
    const std::string cmd = std::string(GRANFLOW_EXE) + " " + args + " > " + out.string();
    if (std::system(cmd.c_str()) != 0) return "";
    std::ifstream in(out);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// A run with bad input exits 2 and its one-line error names `key`.
inline void expect_refused(const std::string& args, const fs::path& dir, const std::string& key) {
    const auto r = run(args, dir);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_NE(r.err.find(key), std::string::npos) << r.err;
}

// Ensemble spectra of a run: tau -> rows of (k, S_perp, err, S_nn, err); `file` is
// ensemble_continuum_spectra.csv.
inline std::map<long, std::vector<std::array<double, 5>>> ensemble_spectra(const fs::path& file) {
    std::ifstream in(file);
    std::string line;
    std::getline(in, line);
    std::map<long, std::vector<std::array<double, 5>>> rows;
    while (std::getline(in, line)) {
        double t, k, S, e, a, b;
        if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &t, &k, &S, &e, &a, &b) == 6)
            rows[std::lround(t)].push_back({k, S, e, a, b});
    }
    return rows;
}

// The mean over the given frames and over shells 2-15 (the 16th, at k_max, is part Nyquist
// modes) of S_perp and S_nn, with the standard errors of those means.
struct ShellMeans {
    double perp, perp_err, nn, nn_err;
};
inline ShellMeans shell_means(const std::map<long, std::vector<std::array<double, 5>>>& rows,
                              const std::vector<long>& taus) {
    double nn = 0, perp = 0, var_nn = 0, var_perp = 0, count = 0;
    for (long t : taus)
        for (std::size_t m = 1; m < 15; ++m) {
            const auto& row = rows.at(t)[m];
            perp += row[1];
            var_perp += row[2] * row[2];
            nn += row[3];
            var_nn += row[4] * row[4];
            count += 1;
        }
    return {perp / count, std::sqrt(var_perp) / count, nn / count, std::sqrt(var_nn) / count};
}

inline fs::path write_scene(const fs::path& dir, const std::string& text) {
    const auto p = dir / "scene.toml";
    std::ofstream(p) << text;
    return p;
}

inline const char* kTiny = R"([run]
kind = "particles"
tau_end = 4.0

[system]
dimension = 2
N = 300
phi = 0.2
epsilon = 0.2
seed = 3

[particles]
equilibration = 2.0
)";

inline nlohmann::json summary(const fs::path& out) {
    std::ifstream in(out / "summary.json");
    return nlohmann::json::parse(in);
}

// No temporary output is left behind in an output directory.
inline void expect_no_temporaries(const fs::path& out) {
    for (const auto& e : fs::directory_iterator(out))
        EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

inline std::size_t lines(const std::string& s) {
    std::size_t n = 0;
    for (char c : s) n += c == '\n';
    return n;
}

} // namespace granflow_test
