// Continuum benchmark: time per right-hand-side evaluation against the time of the FFTs it
// needs, per grid size, and bytes per grid point. Medians over repeats in this run.
//
//   continuum_bench [--sizes 128,256,512,1024,2048] [--repeat R] [--threads T]

#include "bench_common.hpp"

#include "granflow/continuum/config.hpp"
#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/time_integrator.hpp"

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
using bench::median;
using bench::rss_kb;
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
} // namespace

int main(int argc, char** argv) {
    std::vector<int> sizes{128, 256, 512, 1024, 2048};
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
    std::printf("# granflow continuum benchmark: 2D nonlinear RHS (elastic Enskog, phi = 0.25), "
                "%d thread(s), medians of %d\n",
                threads, repeat);
    std::printf("# its FFTs: the 21 padded transforms one RHS does, each on its own array, FFTW "
                "alone\n");
    std::printf("# closure: the RHS with the scenes' default cluster closure, against its 23 "
                "transforms\n");
    std::printf("%6s %10s %12s %8s %11s %8s %14s %10s %12s %14s\n", "N", "RHS ms", "its FFTs ms",
                "ratio", "closure ms", "ratio", "1 fwd+bwd N ms", "steps/s", "bytes/point",
                "RHS/(N^2 lnN)");
    double first_scaled = 0.0;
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
        const int reps = n >= 1024 ? std::max(3, repeat / 3) : repeat;
        const double rhs = time_it([&] { h.rhs(y.data(), f.data()); }, reps);
        // Memory of the solver: state, right-hand side and every scratch array it keeps.
        const double bytes = (rss_kb() - rss0) * 1024.0 / (static_cast<double>(n) * n);
        // The same with the cluster closure of the scenes' defaults (shock viscosity and
        // packed-phase pressure): two more padded transforms (the smoothed compression).
        continuum::HydroOptions oc = o;
        oc.shock_viscosity = continuum::kDefaultShockViscosity;
        oc.packing_pressure = continuum::kDefaultPackingPressure;
        const continuum::Hydrodynamics hc(oc);
        std::vector<double> yc(hc.size(), 0.0), fc(hc.size());
        std::copy(y.begin(), y.end(), yc.begin());
        const double rhs_closure = time_it([&] { hc.rhs(yc.data(), fc.data()); }, reps);

        // Steps per second: the default ImEx4 integrator at a fixed step (6 explicit and 6
        // implicit stages a step, no error-control retries), from the same state.
        continuum::IntegratorConfig ic;
        ic.method = continuum::Method::imex4;
        ic.fixed_step = 0.01;
        continuum::TimeIntegrator integ(
            h.size(), ic, [&](double, const double* yy, double* ff) { h.explicit_rhs(yy, ff); },
            [&](double, const double* yy, double* ff) { h.implicit_rhs(yy, ff); },
            [&](double g, const double* b, double* x) { h.solve_implicit(g, b, x); });
        std::vector<double> ys = y;
        integ.reset(0.0, ys.data());
        const int steps = n >= 1024 ? 2 : 10;
        const auto t0 = std::chrono::steady_clock::now();
        integ.advance_to(steps * ic.fixed_step, ys.data());
        const double step_rate =
            integ.steps() /
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

        // The FFTs one RHS needs, as FFTW executes them, each on its own array as in the RHS
        // (so that they meet the same caches): (d+2)(d+1) padded inverse and
        // (d+2) + d(d+1)/2 + d padded forward transforms (12 + 9 = 21 in 2D).
        const auto& pf = h.grid().padded_fft();
        const int n_inverse = 12, n_forward = 9;
        std::vector<spectral::SpectralField> sp(static_cast<std::size_t>(n_inverse + n_forward),
                                                spectral::SpectralField(pf.spectral_size()));
        std::vector<spectral::RealField> rp(static_cast<std::size_t>(n_inverse + n_forward),
                                            spectral::RealField(pf.real_size(), 0.0));
        const double ffts = time_it(
            [&] {
                for (std::size_t k = 0; k < static_cast<std::size_t>(n_inverse); ++k)
                    pf.backward_unnormalised_destroying(sp[k], rp[k]);
                for (std::size_t k = static_cast<std::size_t>(n_inverse); k < sp.size(); ++k)
                    pf.forward(rp[k], sp[k]);
            },
            reps);
        const auto& nf = h.grid().fft();
        spectral::SpectralField sn(nf.spectral_size());
        spectral::RealField rn(nf.real_size(), 0.5);
        const double pair = time_it(
            [&] {
                nf.forward(rn, sn);
                nf.backward(sn, rn);
            },
            reps);
        // Growth with the grid: RHS time over N^2 ln N, relative to the first size.
        const double scaled = rhs / (static_cast<double>(n) * n * std::log(static_cast<double>(n)));
        if (first_scaled == 0.0) first_scaled = scaled;
        std::printf("%6d %10.3f %12.3f %8.2f %11.3f %8.2f %14.3f %10.2f %12.0f %14.2f\n", n,
                    rhs * 1e3, ffts * 1e3, rhs / ffts, rhs_closure * 1e3,
                    rhs_closure / (ffts * 23.0 / 21.0), pair * 1e3, step_rate, bytes,
                    scaled / first_scaled);
        std::fflush(stdout);
    }
    return 0;
}
