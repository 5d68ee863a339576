// granflow dispersion: the HCS linear theory for one state point, as a table, a CSV, a plot
// and (with --json) one JSON object.

#include "dispersion_command.hpp"

#include "granflow/linear_theory.hpp"
#include "granflow/output.hpp"
#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <numbers>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace granflow {

namespace {
nlohmann::json optional_number(const std::optional<double>& x) {
    return x ? nlohmann::json(*x) : nlohmann::json(nullptr);
}
} // namespace

int run_dispersion(const DispersionOptions& o) {
    if (o.dimension != 2 && o.dimension != 3)
        throw InputError("--dim " + std::to_string(o.dimension) + ": must be 2 or 3");
    // Enskog's fluid ends at random close packing; below 1e-6 the mean free path exceeds any box.
    if (!(o.phi >= 1e-6 && o.phi < physics::torquato_close_packing(o.dimension)))
        throw InputError("--phi " + std::to_string(o.phi) +
                         ": volume fraction must lie in [1e-6, random close packing " +
                         std::to_string(physics::torquato_close_packing(o.dimension)) + ")");
    if (!(o.alpha > 0 && o.alpha < 1))
        throw InputError("--alpha " + std::to_string(o.alpha) +
                         ": must lie in (0, 1) (the HCS cools)");
    if (o.L && !(*o.L >= 1 && *o.L <= 1e7))
        throw InputError("--L " + std::to_string(*o.L) + ": must lie in [1, 1e7] sigma");
    if (o.spectra_tau && !o.L) throw InputError("--spectra-tau needs --L (the box's shells)");
    if (o.spectra_tau && !(*o.spectra_tau >= 0 && *o.spectra_tau <= 1e4))
        throw InputError("--spectra-tau " + std::to_string(*o.spectra_tau) +
                         ": must lie in [0, 1e4]");
    if (!(o.shells >= 1 && o.shells <= 100000))
        throw InputError("--shells " + std::to_string(o.shells) + ": must lie in [1, 100000]");
    physics::GasModel model;
    model.d = o.dimension;
    model.alpha = o.alpha;
    try {
        model.model = physics::parse_transport_model(o.transport);
    } catch (const std::invalid_argument& e) {
        throw InputError(std::string("--transport: ") + e.what());
    }
    const LinearTheory theory(model, o.phi);
    NoiseScale noise;
    bool granular = false;
    try {
        granular = physics::parse_noise(o.noise, o.dimension, o.alpha);
    } catch (const std::invalid_argument& e) {
        throw InputError("--noise " + o.noise + ": " + e.what());
    }
    if (granular) {
        noise.stress = physics::measured_stress_noise_ratio(o.alpha, o.phi);
    }
    const double q_perp = theory.q_perp_star();
    const auto q_heat = theory.q_heat_star();

    // Table and CSV of z_mu(q)/gamma0 up to 1.5 q_perp* (or 1.5 q_m when the box mode lies
    // beyond).
    double q_max = 1.5 * q_perp;
    std::optional<LinearTheory::Box> box;
    if (o.L) {
        box = theory.box(*o.L);
        q_max = std::max(q_max, 1.2 * box->q_m);
    }
    std::ostringstream csv;
    csv << "# granflow dispersion: d=" << o.dimension << " phi=" << o.phi << " alpha=" << o.alpha
        << " transport=" << o.transport << "\n";
    csv << "# q_perp_star=" << q_perp << " q_H_star=" << (q_heat ? *q_heat : NAN);
    if (box) csv << " q_m=" << box->q_m;
    csv << "\nq,z_perp_over_gamma0,z_heat_over_gamma0,re_z_sound_over_gamma0,im_z_sound_over_"
           "gamma0\n";
    const int points = 200;
    const double g0 = theory.gamma0();
    const bool table = !o.json && !o.quiet;
    if (table)
        std::printf("%10s %14s %14s %14s %14s\n", "q", "z_perp/g0", "z_H/g0", "Re z_s/g0",
                    "Im z_s/g0");
    for (int i = 0; i <= points; ++i) {
        const double q = q_max * i / points;
        const auto r = theory.rates_at_q(q);
        csv << q << "," << r.shear / g0 << "," << r.heat / g0 << "," << r.sound_plus.real() / g0
            << "," << r.sound_plus.imag() / g0 << "\n";
        if (table && i % 20 == 0)
            std::printf("%10.4f %14.6f %14.6f %14.6f %14.6f\n", q, r.shear / g0, r.heat / g0,
                        r.sound_plus.real() / g0, r.sound_plus.imag() / g0);
    }
    prepare_output_directory(o.out_dir);
    const auto csv_path = std::filesystem::path(o.out_dir) / "dispersion.csv";
    write_text_file(csv_path, csv.str());

    nlohmann::json j = {
        {"dimension", o.dimension},
        {"phi", o.phi},
        {"alpha", o.alpha},
        {"transport", o.transport},
        {"gamma0", g0},
        {"nu_hat", theory.nu_hat()},
        {"l0", theory.mean_free_path()},
        {"t0", theory.mean_free_time()},
        {"q_perp_star", q_perp},
        {"q_H_star", optional_number(q_heat)},
        {"q_perp_star_closed_form", theory.q_perp_star_closed_form()},
        {"q_H_star_closed_form", optional_number(theory.q_heat_star_closed_form())},
        {"csv", csv_path.string()},
    };
    if (box) {
        j["L"] = *o.L;
        j["q_m"] = box->q_m;
        j["tau_perp"] = optional_number(box->tau_perp);
        j["tau_H"] = optional_number(box->tau_heat);
        j["tau_tr"] = box->tau_transition;
    }
    if (o.spectra_tau) {
        nlohmann::json k = nlohmann::json::array(), nn = k, par = k, perp = k, tt = k;
        for (int m = 1; m <= o.shells; ++m) {
            const double km = 2.0 * std::numbers::pi * m / *o.L;
            const auto s = theory.noisy_spectra(km, *o.spectra_tau, noise);
            k.push_back(km);
            nn.push_back(s.nn);
            par.push_back(s.par);
            perp.push_back(s.perp);
            tt.push_back(s.ee);
        }
        j["noisy_spectra"] = {{"tau", *o.spectra_tau},
                              {"k", k},
                              {"nn", nn},
                              {"par", par},
                              {"perp", perp},
                              {"theta", tt},
                              {"noise", o.noise},
                              {"stress_noise", noise.stress}};
    }
    if (o.plot) {
        const std::string script = std::string(GRANFLOW_SOURCE_DIR) + "/scripts/plot_dispersion.py";
        const std::string cmd =
            "/usr/bin/python3 '" + script + "' '" + csv_path.string() + "' > /dev/null";
        if (std::system(cmd.c_str()) != 0)
            std::fprintf(stderr, "granflow: warning: plot not made (%s failed)\n", script.c_str());
        else
            j["plot"] = (std::filesystem::path(o.out_dir) / "dispersion.png").string();
    }
    if (o.json) {
        std::cout << j.dump() << "\n";
    } else if (table) {
        std::printf(
            "\ngamma0 = %.6g  nu_hat = %.6g  l0 = %.6g\nq_perp* = %.6g (closed form %.6g)\n", g0,
            theory.nu_hat(), theory.mean_free_path(), q_perp, theory.q_perp_star_closed_form());
        if (q_heat) std::printf("q_H*    = %.6g\n", *q_heat);
        if (box)
            std::printf("box L = %g: q_m = %.6g, tau_perp = %s, tau_H = %s, tau_tr = %.6g\n", *o.L,
                        box->q_m, box->tau_perp ? std::to_string(*box->tau_perp).c_str() : "stable",
                        box->tau_heat ? std::to_string(*box->tau_heat).c_str() : "stable",
                        box->tau_transition);
        std::printf("CSV: %s\n", csv_path.string().c_str());
    }
    return 0;
}

} // namespace granflow
