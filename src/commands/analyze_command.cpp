#include "analyze_command.hpp"

#include "granflow/analysis/field_file.hpp"
#include "granflow/analysis/frame_analysis.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/output.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace granflow {

namespace {
nlohmann::json number(double x) {
    return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}
} // namespace

int run_analyze(const AnalyzeOptions& o) {
    if (!std::filesystem::exists(o.file)) throw InputError(o.file + ": no such file");
    // --bin 0 (the default) means the grid spacing; nan, inf and negative widths mean nothing.
    if (!(o.bin >= 0 && o.bin < 1e7))
        throw InputError("--bin " + std::to_string(o.bin) + ": must be a positive width in sigma");
    for (double t : o.taus)
        if (!std::isfinite(t)) throw InputError("--tau " + std::to_string(t) + ": not a tau");
    if (!(o.dense_threshold > 0))
        throw InputError("--dense-threshold " + std::to_string(o.dense_threshold) +
                         ": must be positive");
    const auto file = analysis::open_field_file(o.file);
    // Frames: all, or the nearest to each asked tau.
    std::vector<std::size_t> frames;
    if (o.taus.empty()) {
        for (std::size_t k = 0; k < file.frames(); ++k) frames.push_back(k);
    } else {
        for (double t : o.taus) {
            std::size_t best = 0;
            for (std::size_t k = 1; k < file.frames(); ++k)
                if (std::abs(file.tau[k] - t) < std::abs(file.tau[best] - t)) best = k;
            if (std::abs(file.tau[best] - t) > 1e-6 * std::max(1.0, std::abs(t)) && !o.quiet &&
                !o.json)
                std::fprintf(stderr, "granflow: --tau %g: using the nearest frame, tau = %g\n", t,
                             file.tau[best]);
            frames.push_back(best);
        }
    }
    analysis::AnalysisOptions ao;
    ao.dr = o.bin > 0 ? o.bin : file.L / file.M;
    ao.dense_threshold = o.dense_threshold;
    ao.model = file.model;
    // Haff's law per collision for this gas (kinetic_theory.hpp): ln E/E(0) = -rate tau.
    const double rate = file.alpha < 1 ? physics::hcs_decay_per_collision(file.d, file.alpha) : 0;

    const std::filesystem::path out =
        o.out_dir.empty() ? std::filesystem::path(o.file).parent_path() /
                                ("analysis_" + std::filesystem::path(o.file).stem().string())
                          : std::filesystem::path(o.out_dir);
    prepare_output_directory(out);
    PendingFile pending(out / "analysis.h5");
    auto h5file = h5::File::create(pending.temporary().string());
    auto root = h5file.root();
    root.attribute("source", o.file);
    root.attribute("kind", std::string(analysis::to_string(file.kind)));
    root.attribute("bin", ao.dr);
    root.attribute("dense_threshold", ao.dense_threshold);

    std::ostringstream csv, corr, spec, pdf;
    csv << "tau,energy_ratio,haff_ratio,xi,shear_fraction,density_contrast,dense_mass_fraction,"
           "flow_fraction,temperature,xi_error,xi_deepest,xi_significance\n";
    corr << "tau,r,G_nn,G_ee,G_par,G_perp\n";
    spec << "tau,k,modes,S_nn,S_par,S_perp,S_ee\n";
    pdf << "tau,n_over_mean_low,n_over_mean_high,pdf\n";
    nlohmann::json jframes = nlohmann::json::array();
    std::vector<double> s_tau, s_E, s_haff, s_xi, s_shear, s_contrast, s_dense, s_flow;
    for (std::size_t k : frames) {
        const auto a = analysis::analyse_frame(file.frame(k), ao);
        const double tau = file.tau[k], lnE = file.ln_energy_ratio[k];
        const double E = std::exp(lnE), haff = std::exp(lnE + rate * tau);
        s_tau.push_back(tau);
        s_E.push_back(E);
        s_haff.push_back(haff);
        s_xi.push_back(a.xi);
        s_shear.push_back(a.shear_fraction);
        s_contrast.push_back(a.density_contrast);
        s_dense.push_back(a.dense_mass_fraction);
        s_flow.push_back(a.flow_fraction);
        char line[512];
        std::snprintf(line, sizeof line,
                      "%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.6g,%.10g,%.4g\n",
                      tau, E, haff, a.xi, a.shear_fraction, a.density_contrast,
                      a.dense_mass_fraction, a.flow_fraction, a.temperature, a.vortex.error,
                      a.vortex.deepest, a.vortex.significance);
        csv << line;
        for (std::size_t b = 0; b < a.G.r.size(); ++b) {
            if (a.G.counts[b] == 0) continue;
            std::snprintf(line, sizeof line, "%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n", tau, a.G.r[b],
                          a.G.nn[b], a.G.ee[b], a.G.par[b], a.G.perp[b]);
            corr << line;
        }
        for (std::size_t b = 0; b < a.S.k.size(); ++b) {
            std::snprintf(line, sizeof line, "%.10g,%.10g,%ld,%.10g,%.10g,%.10g,%.10g\n", tau,
                          a.S.k[b], a.S.modes[b], a.S.nn[b], a.S.par[b], a.S.perp[b], a.S.ee[b]);
            spec << line;
        }
        for (std::size_t b = 0; b < a.pdf.size(); ++b) {
            std::snprintf(line, sizeof line, "%.10g,%.6g,%.6g,%.10g\n", tau, a.pdf_edges[b],
                          a.pdf_edges[b + 1], a.pdf[b]);
            pdf << line;
        }
        auto g = root.group("frames/" + std::to_string(k));
        g.attribute("tau", tau);
        g.attribute("energy_ratio", E);
        g.attribute("haff_ratio", haff);
        g.attribute("xi", a.xi);
        g.attribute("xi_error", a.vortex.error);
        g.attribute("xi_deepest", a.vortex.deepest);
        g.attribute("xi_significance", a.vortex.significance);
        g.attribute("temperature", a.temperature);
        const auto nb = static_cast<std::uint64_t>(a.G.r.size());
        g.write("r", a.G.r, {nb});
        g.write("G_nn", a.G.nn, {nb});
        g.write("G_ee", a.G.ee, {nb});
        g.write("G_par", a.G.par, {nb});
        g.write("G_perp", a.G.perp, {nb});
        const auto ns = static_cast<std::uint64_t>(a.S.k.size());
        g.write("k", a.S.k, {ns});
        g.write("S_nn", a.S.nn, {ns});
        g.write("S_par", a.S.par, {ns});
        g.write("S_perp", a.S.perp, {ns});
        g.write("S_ee", a.S.ee, {ns});
        g.write("density_pdf_edges", a.pdf_edges, {static_cast<std::uint64_t>(a.pdf_edges.size())});
        g.write("density_pdf", a.pdf, {static_cast<std::uint64_t>(a.pdf.size())});
        jframes.push_back({{"frame", k},
                           {"tau", tau},
                           {"energy_ratio", E},
                           {"haff_ratio", haff},
                           {"xi", number(a.xi)},
                           {"xi_error", number(a.vortex.error)},
                           {"xi_deepest", number(a.vortex.deepest)},
                           {"xi_significance", a.vortex.significance},
                           {"shear_fraction", a.shear_fraction},
                           {"density_contrast", a.density_contrast},
                           {"dense_mass_fraction", a.dense_mass_fraction},
                           {"flow_fraction", a.flow_fraction},
                           {"clock_ratio", a.clock_ratio},
                           {"temperature", a.temperature}});
    }
    const auto nf = static_cast<std::uint64_t>(s_tau.size());
    root.write("tau", s_tau, {nf});
    root.write("energy_ratio", s_E, {nf});
    root.write("haff_ratio", s_haff, {nf});
    root.write("xi", s_xi, {nf});
    root.write("shear_fraction", s_shear, {nf});
    root.write("density_contrast", s_contrast, {nf});
    root.write("dense_mass_fraction", s_dense, {nf});
    root.write("flow_fraction", s_flow, {nf});
    h5file.close();
    pending.commit();
    write_text_file(out / "analysis.csv", csv.str());
    write_text_file(out / "correlations.csv", corr.str());
    write_text_file(out / "spectra.csv", spec.str());
    write_text_file(out / "density_pdf.csv", pdf.str());
    const nlohmann::json summary = {{"file", o.file},      {"kind", analysis::to_string(file.kind)},
                                    {"dimension", file.d}, {"grid", file.M},
                                    {"L", file.L},         {"alpha", file.alpha},
                                    {"bin", ao.dr},        {"out", out.string()},
                                    {"frames", jframes}};
    if (o.json)
        std::cout << summary.dump() << "\n";
    else if (!o.quiet)
        std::cout << summary.dump(2) << "\n";
    return 0;
}

} // namespace granflow
