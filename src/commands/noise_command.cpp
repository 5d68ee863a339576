// granflow noise: how far the particles' transverse-velocity noise in the homogeneous cooling
// state is from the Landau-Lifshitz noise at their own temperature (particle/hcs_noise.hpp).

#include "noise_command.hpp"

#include "hcs_noise.hpp"

#include "granflow/linear_theory.hpp"
#include "granflow/physics/gas_model.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/progress.hpp"
#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <string>

namespace granflow {

int run_noise(const NoiseOptions& o) {
    if (o.alphas.empty()) throw InputError("--alpha: give at least one restitution coefficient");
    if (o.phis.empty()) throw InputError("--phi: give at least one area fraction");
    for (double a : o.alphas)
        if (!(a >= 0.5 && a <= 1))
            throw InputError("--alpha " + std::to_string(a) + ": must lie in [0.5, 1]");
    for (double phi : o.phis)
        if (!(phi >= 0.01 && phi <= 0.5))
            throw InputError("--phi " + std::to_string(phi) + ": must lie in [0.01, 0.5]");
    if (!(o.runs >= 2 && o.runs <= 1000))
        throw InputError("--runs " + std::to_string(o.runs) + ": must lie in [2, 1000]");
    if (o.n != 0 && !(o.n >= 20 && o.n <= 1000000))
        throw InputError("--n " + std::to_string(o.n) + ": must be 0 or lie in [20, 1e6]");
    if (!(o.k_over_kperp >= 1.05 && o.k_over_kperp <= 10))
        throw InputError("--k-over-kperp " + std::to_string(o.k_over_kperp) +
                         ": must lie in [1.05, 10] (the box must be stable)");
    if (!(o.length >= 100 && o.length <= 1e7))
        throw InputError("--length " + std::to_string(o.length) + ": must lie in [100, 1e7]");
    if (!(o.fit_to > 0.01 && o.fit_to < o.fit_from && o.fit_from < 1))
        throw InputError("--fit-from " + std::to_string(o.fit_from) + " --fit-to " +
                         std::to_string(o.fit_to) + ": need 0.01 < fit-to < fit-from < 1");
    if (!(o.relax >= 0 && o.relax <= 1e6))
        throw InputError("--relax " + std::to_string(o.relax) + ": must lie in [0, 1e6]");
    auto rows = nlohmann::json::array();
    const bool table = !o.json && !o.quiet;
    bool header_printed = false;
    for (double alpha : o.alphas)
        for (double phi : o.phis) {
            const physics::GasModel model{2, alpha, physics::TransportModel::garzo_dufty};
            const auto c = linear_coefficients(model, phi);
            const double k_perp = std::sqrt(c.zeta_star / (2.0 * c.nu_hat)); // 1/sigma
            const double n_density = physics::number_density(2, phi);
            int N = o.n;
            if (N == 0) {
                if (alpha == 1.0)
                    throw InputError("--n: give the number of disks at alpha = 1 (no threshold)");
                const double L = 2.0 * std::numbers::pi / (o.k_over_kperp * k_perp);
                N = static_cast<int>(std::lround(n_density * L * L));
                if (N < 20)
                    throw InputError("--alpha " + std::to_string(alpha) + " --phi " +
                                     std::to_string(phi) + ": a box stable at --k-over-kperp " +
                                     std::to_string(o.k_over_kperp) + " holds " +
                                     std::to_string(N) +
                                     " disks, fewer than 20 (too small for "
                                     "hydrodynamics)");
            }
            particle::HcsNoiseOptions ho;
            ho.n = static_cast<std::size_t>(N);
            ho.phi = phi;
            ho.alpha = alpha;
            ho.seed = o.seed;
            ho.length = o.length;
            ho.relax = o.relax;
            ho.fit_from = o.fit_from;
            ho.fit_to = o.fit_to;
            // The elastic gas in the same box: its S_nn(k) and S_par(k) are the equilibrium
            // values the linear theory's ratios are relative to.
            particle::HcsNoiseOptions elastic = ho;
            elastic.alpha = 1.0;
            particle::HcsNoiseEnsemble e, el;
            char what[64];
            std::snprintf(what, sizeof what, "noise alpha %g phi %g", alpha, phi);
            Progress progress(what, "runs", 0.0, 2.0 * o.runs, !o.quiet);
            const auto t0 = std::chrono::steady_clock::now();
            auto report = [&](int offset) {
                return [&, offset](int done) {
                    const double s =
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                            .count();
                    char rate[64];
                    std::snprintf(rate, sizeof rate, "%.1f s per run", s / (offset + done));
                    progress.update(offset + done, rate);
                };
            };
            try {
                e = particle::measure_hcs_noise_ensemble(ho, o.runs, report(0));
                el = particle::measure_hcs_noise_ensemble(elastic, o.runs, report(o.runs));
                progress.finish();
            } catch (const std::exception& x) {
                throw InputError("--alpha " + std::to_string(alpha) + " --phi " +
                                 std::to_string(phi) + ": " + x.what());
            }
            const double k = e.mean.k;
            const auto theory = LinearTheory(model, phi).noisy_spectra(k, 1e5); // stationary
            auto ratio_se = [](double a, double sa, double b, double sb) {
                return a / b * std::sqrt(sa * sa / (a * a) + sb * sb / (b * b));
            };
            const double nn = e.mean.s_nn / el.mean.s_nn;
            const double nn_se = ratio_se(e.mean.s_nn, e.s_nn_se, el.mean.s_nn, el.s_nn_se);
            const double par = e.mean.s_par / el.mean.s_par;
            const double par_se = ratio_se(e.mean.s_par, e.s_par_se, el.mean.s_par, el.s_par_se);
            const double tt = e.mean.s_tt / el.mean.s_tt;
            const double tt_se = ratio_se(e.mean.s_tt, e.s_tt_se, el.mean.s_tt, el.s_tt_se);
            // The longitudinal noise the particles' stationary spectra ask of the linear theory:
            // the spectra are linear in the noise, S = s_w S(1, 0) + s_q S(0, 1), so (s_w, s_q)
            // is the weighted least-squares solution of the three ratios (S_nn, S_par, S_tt).
            const auto lt = LinearTheory(model, phi);
            const auto sw = lt.noisy_spectra(k, 1e5, {1.0, 0.0});
            const auto sq = lt.noisy_spectra(k, 1e5, {0.0, 1.0});
            const std::array<double, 3> meas{nn, par, tt}, err{nn_se, par_se, tt_se};
            const std::array<double, 3> aw{sw.nn, sw.par, sw.ee}, aq{sq.nn, sq.par, sq.ee};
            double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
            for (int i = 0; i < 3; ++i) {
                const double w = 1.0 / (err[i] * err[i]);
                a11 += w * aw[i] * aw[i];
                a12 += w * aw[i] * aq[i];
                a22 += w * aq[i] * aq[i];
                b1 += w * aw[i] * meas[i];
                b2 += w * aq[i] * meas[i];
            }
            const double det = a11 * a22 - a12 * a12;
            const double fit_w = (a22 * b1 - a12 * b2) / det, fit_q = (a11 * b2 - a12 * b1) / det;
            double chi2 = 0.0;
            for (int i = 0; i < 3; ++i) {
                const double d = (fit_w * aw[i] + fit_q * aq[i] - meas[i]) / err[i];
                chi2 += d * d;
            }
            const double nu_gd = model.transport(n_density, 1.0).eta / n_density;
            const double k_ratio = k_perp > 0 ? k / k_perp : 0.0;
            if (table && !header_printed) {
                header_printed = true;
                std::printf(
                    "%6s %6s %6s %6s | %16s %7s | %16s %7s | %16s %7s | %16s %7s | %16s %6s %6s "
                    "| %15s %7s\n",
                    "alpha", "phi", "N", "k/kp*", "S_perp", "theory", "S_nn/S_nn(el)", "theory",
                    "S_par/S_par(el)", "theory", "S_tt/S_tt(el)", "theory", "r = D/D_LL", "A",
                    "A(el)", "nu", "nu_GD");
            }
            if (o.json)
                rows.push_back({{"alpha", alpha},
                                {"phi", phi},
                                {"n", N},
                                {"runs", o.runs},
                                {"k_sigma", k},
                                {"k_over_kperp", k_ratio},
                                {"s_perp", e.mean.s_perp},
                                {"s_perp_standard_error", e.s_perp_se},
                                {"s_perp_theory", theory.perp},
                                {"s_nn_over_elastic", nn},
                                {"s_nn_over_elastic_standard_error", nn_se},
                                {"s_nn_theory", theory.nn},
                                {"s_par_over_elastic", par},
                                {"s_par_over_elastic_standard_error", par_se},
                                {"s_par_theory", theory.par},
                                {"s_tt_over_elastic", tt},
                                {"s_tt_over_elastic_standard_error", tt_se},
                                {"s_tt_theory", theory.ee},
                                {"fit_stress_noise", fit_w},
                                {"fit_heat_noise", fit_q},
                                {"fit_chi2", chi2},
                                {"lambda", e.mean.lambda},
                                {"lambda_standard_error", e.lambda_se},
                                {"zeta", e.mean.zeta},
                                {"zeta_theory", c.zeta_star},
                                {"ratio", e.mean.ratio},
                                {"ratio_standard_error", e.ratio_se},
                                {"intercept", e.mean.intercept},
                                {"intercept_elastic", el.mean.intercept},
                                {"nu", e.mean.nu},
                                {"nu_standard_error", e.nu_se},
                                {"nu_elastic", el.mean.nu},
                                {"nu_garzo_dufty", nu_gd},
                                {"collision_rate", e.mean.collision_rate}});
            else if (table)
                std::printf("%6.3f %6.3f %6d %6.3f | %7.4f +- %6.4f %7.4f | %7.4f +- %6.4f %7.4f | "
                            "%7.4f +- %6.4f %7.4f | %7.4f +- %6.4f %7.4f | %7.4f +- %6.4f %6.3f "
                            "%6.3f | %7.4f +- %5.4f %7.4f\n",
                            alpha, phi, N, k_ratio, e.mean.s_perp, e.s_perp_se, theory.perp, nn,
                            nn_se, theory.nn, par, par_se, theory.par, tt, tt_se, theory.ee,
                            e.mean.ratio, e.ratio_se, e.mean.intercept, el.mean.intercept,
                            e.mean.nu, e.nu_se, nu_gd);
        }
    if (o.json && !o.quiet)
        std::cout << nlohmann::json{{"length", o.length}, {"points", rows}}.dump(2) << "\n";
    return 0;
}

} // namespace granflow
