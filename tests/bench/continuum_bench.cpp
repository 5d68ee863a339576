// Continuum benchmark: time per right-hand-side evaluation against the time of the FFTs it
// needs, per grid size, and bytes per grid point. Medians over repeats in this run.
//
//   continuum_bench [--sizes 128,256,512] [--repeat R] [--threads T]

#include "granflow/continuum/hydrodynamics.hpp"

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

namespace {
double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}
template <class F>
double time_it(F f, int repeat) {
    std::vector<double> t;
    for (int r = 0; r < repeat; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        f();
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return median(t);
}
long rss_kb() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return 0;
}
} // namespace

int main(int argc, char** argv) {
    std::vector<int> sizes{128, 256, 512};
    int repeat = 5, threads = 1;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--sizes") && i + 1 < argc) {
            sizes.clear();
            std::stringstream ss(argv[++i]);
            std::string tok;
            while (std::getline(ss, tok, ',')) sizes.push_back(std::stoi(tok));
        } else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
            repeat = std::atoi(argv[++i]);
        } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
            threads = std::atoi(argv[++i]);
        } else {
            std::fprintf(stderr,
                         "usage: continuum_bench [--sizes 128,256] [--repeat R] [--threads T]\n");
            return 2;
        }
    }
    std::printf("# granflow continuum benchmark: 2D nonlinear RHS, %d thread(s), medians of %d\n",
                threads, repeat);
    std::printf("%6s %12s %14s %16s %8s %14s\n", "N", "RHS ms", "its FFTs ms", "1 fwd+bwd N ms",
                "ratio", "bytes/point");
    for (int n : sizes) {
        const long rss0 = rss_kb();
        continuum::HydroOptions o;
        o.model = physics::GasModel{2, 0.9, physics::TransportModel::elastic_enskog};
        o.phi0 = 0.25;
        o.L = 500.0;
        o.grid = n;
        o.threads = threads;
        continuum::Hydrodynamics h(o);
        std::vector<double> y(h.size(), 0.0), f(h.size());
        // A smooth non-trivial state.
        for (std::size_t k = 0; k < h.field_count(); ++k) {
            auto r = h.grid().real_field();
            for (std::size_t p = 0; p < r.size(); ++p) r[p] = 0.1 * std::sin(0.001 * p * (k + 1));
            h.from_real(r, k, y.data());
        }
        const double rhs = time_it([&] { h.rhs(y.data(), f.data()); }, repeat);
        // The FFTs one RHS needs: (d+2)(d+1) padded inverse and d+2 + d(d+1)/2 + d padded
        // forward transforms (21 in 2D).
        const auto& pf = h.grid().padded_fft();
        spectral::SpectralField s(pf.spectral_size());
        spectral::RealField r(pf.real_size(), 0.5);
        const double one_pad = time_it(
                                   [&] {
                                       pf.forward(r, s);
                                       pf.backward(s, r);
                                   },
                                   repeat) /
                               2.0;
        const double ffts = 21.0 * one_pad;
        const auto& nf = h.grid().fft();
        spectral::SpectralField sn(nf.spectral_size());
        spectral::RealField rn(nf.real_size(), 0.5);
        const double pair = time_it(
            [&] {
                nf.forward(rn, sn);
                nf.backward(sn, rn);
            },
            repeat);
        const double bytes = (rss_kb() - rss0) * 1024.0 / (static_cast<double>(n) * n);
        std::printf("%6d %12.3f %14.3f %16.3f %8.2f %14.0f\n", n, rhs * 1e3, ffts * 1e3, pair * 1e3,
                    rhs / ffts, bytes);
    }
    return 0;
}
