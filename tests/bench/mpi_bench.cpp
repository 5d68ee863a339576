// Distributed continuum benchmark: one nonlinear right-hand side (with the scenes' cluster
// closure) on the ranks of mpirun, per grid, with this rank count's memory per grid point and
// the bytes each rank sends per RHS (docs/parallel.md turns these into strong scaling and a
// cost model). Medians over repeats, each started together (barrier).
//
//   mpirun -np P mpi_bench [--cases 2:1024,3:128] [--repeat R]

#include "bench_common.hpp"

#include "granflow/continuum/config.hpp"
#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/parallel/communicator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace granflow;

using granflow::bench::median;
using granflow::bench::rss_kb;

int main(int argc, char** argv) {
    parallel::Session session(argc, argv);
    const auto& comm = parallel::Communicator::world();
    std::vector<std::pair<int, int>> cases{{2, 1024}, {3, 128}};
    int repeat = 7;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--cases") && i + 1 < argc) {
            cases.clear();
            std::stringstream ss(argv[++i]);
            std::string tok;
            while (std::getline(ss, tok, ','))
                cases.emplace_back(std::stoi(tok.substr(0, tok.find(':'))),
                                   std::stoi(tok.substr(tok.find(':') + 1)));
        } else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
            repeat = std::atoi(argv[++i]);
        } else {
            if (comm.root())
                std::fprintf(stderr, "usage: mpi_bench [--cases 2:1024,3:128] [--repeat R]\n");
            return 2;
        }
    }
    if (comm.root()) {
        std::printf("# granflow distributed RHS (elastic Enskog, alpha = 0.9, cluster closure), "
                    "%d rank(s), medians of %d\n",
                    comm.size(), repeat);
        std::printf("%3s %6s %6s %10s %14s %16s %18s\n", "d", "N", "ranks", "RHS ms",
                    "ns/point/rank", "bytes/point/rank", "sent MB/RHS/rank");
    }
    for (const auto& [d, n] : cases) {
        const long rss0 = rss_kb();
        continuum::HydroOptions o;
        o.model = physics::GasModel{d, 0.9, physics::TransportModel::elastic_enskog};
        o.phi0 = d == 2 ? 0.25 : 0.2;
        o.L = d == 2 ? 4.0 * n : 4.0 * n;
        o.grid = n;
        o.shock_viscosity = continuum::kDefaultShockViscosity;
        o.packing_pressure = continuum::kDefaultPackingPressure;
        const continuum::Hydrodynamics h(o, comm);
        std::vector<double> y(h.size(), 0.0), f(h.size());
        for (std::size_t k = 0; k < h.field_count(); ++k) {
            auto r = h.grid().real_field();
            for (std::size_t p = 0; p < r.size(); ++p) r[p] = 0.1 * std::sin(0.001 * p * (k + 1));
            h.from_real(r, k, y.data());
        }
        h.rhs(y.data(), f.data()); // first touch of every scratch array
        const double points = std::pow(static_cast<double>(n), d);
        // Resident memory of this rank's solver per grid point it owns (the largest rank).
        const double bytes = comm.max((rss_kb() - rss0) * 1024.0 / (points / comm.size()));
        std::vector<double> t;
        for (int r = 0; r < repeat; ++r) {
            double sync = 0.0;
            comm.sum(&sync, 1); // a barrier
            const auto t0 = std::chrono::steady_clock::now();
            h.rhs(y.data(), f.data());
            t.push_back(comm.max(
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
        }
        const double rhs = median(t);
        // What one RHS sends per rank: each distributed r2c/c2r of a padded field transposes
        // its complex slab twice, (P-1)/P of it leaving the rank; the padding exchanges send
        // the resolved modes of each field once each way. Transforms per RHS: (d+2)(d+1)
        // inverse, (d+2) + d(d+1)/2 + d forward, 2 for the shock viscosity's compression.
        const double P = comm.size(), m = 1.5 * n;
        const double transforms = (d + 2) * (d + 1) + (d + 2) + d * (d + 1) / 2 + d + 2;
        const double slab = std::pow(m, d - 1) * (m / 2 + 1) * 16.0 / P; // bytes per rank
        const double padding = std::pow(static_cast<double>(n) - 1, d - 1) * (n / 2) * 16.0 / P;
        const double sent = transforms * (2 * slab + padding) * (P - 1) / P;
        if (comm.root())
            std::printf("%3d %6d %6d %10.2f %14.2f %16.0f %18.2f\n", d, n, comm.size(), rhs * 1e3,
                        rhs * 1e9 / (points / P), bytes, sent / 1e6);
        std::fflush(stdout);
    }
    return 0;
}
