#include "ensemble_run.hpp"

#include "child_run.hpp"

#include "granflow/analysis/field_file.hpp"
#include "granflow/analysis/frame_analysis.hpp"
#include "granflow/output.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>

namespace granflow {

namespace {

std::string member_name(long r) {
    char b[32];
    std::snprintf(b, sizeof b, "r%03ld", r);
    return b;
}

// Mean and standard error over realisations.
struct Stat {
    std::vector<double> x;
    void add(double v) {
        if (std::isfinite(v)) x.push_back(v);
    }
    double mean() const {
        double s = 0;
        for (double v : x) s += v;
        return x.empty() ? NAN : s / static_cast<double>(x.size());
    }
    double error() const {
        if (x.size() < 2) return NAN;
        const double m = mean();
        double s = 0;
        for (double v : x) s += (v - m) * (v - m);
        return std::sqrt(s / static_cast<double>(x.size() - 1) / static_cast<double>(x.size()));
    }
};

// The ensemble average of the frame analysis of one kind of file over the members.
nlohmann::json average(const std::filesystem::path& out, const std::vector<std::string>& files,
                       const std::string& tag) {
    struct Frame {
        Stat tau, E, haff, xi, shear, contrast, flow;
        std::vector<double> k, r;
        std::vector<Stat> s_perp, s_nn, g_perp, g_nn;
    };
    std::map<std::size_t, Frame> frames;
    for (const auto& path : files) {
        const auto f = analysis::open_field_file(path);
        analysis::AnalysisOptions o;
        o.dr = f.L / f.M;
        o.model = f.model;
        const double rate = f.alpha < 1 ? physics::hcs_decay_per_collision(f.d, f.alpha) : 0.0;
        for (std::size_t k = 0; k < f.frames(); ++k) {
            const auto a = analysis::analyse_frame(f.frame(k), o);
            auto& fr = frames[k];
            fr.tau.add(f.tau[k]);
            fr.E.add(std::exp(f.ln_energy_ratio[k]));
            fr.haff.add(std::exp(f.ln_energy_ratio[k] + rate * f.tau[k]));
            fr.xi.add(a.xi);
            fr.shear.add(a.shear_fraction);
            fr.contrast.add(a.density_contrast);
            fr.flow.add(a.flow_fraction);
            if (fr.k.empty()) {
                fr.k = a.S.k;
                fr.r = a.G.r;
                fr.s_perp.resize(a.S.k.size());
                fr.s_nn.resize(a.S.k.size());
                fr.g_perp.resize(a.G.r.size());
                fr.g_nn.resize(a.G.r.size());
            }
            for (std::size_t b = 0; b < fr.k.size() && b < a.S.k.size(); ++b) {
                fr.s_perp[b].add(a.S.perp[b]);
                fr.s_nn[b].add(a.S.nn[b]);
            }
            for (std::size_t b = 0; b < fr.r.size() && b < a.G.r.size(); ++b) {
                fr.g_perp[b].add(a.G.perp[b]);
                fr.g_nn[b].add(a.G.nn[b]);
            }
        }
    }
    std::ostringstream csv, spec, corr;
    csv << "tau,members,E,E_err,haff_ratio,haff_ratio_err,xi,xi_err,shear_fraction,"
           "shear_fraction_err,density_contrast,density_contrast_err,flow_fraction,"
           "flow_fraction_err\n";
    spec << "tau,k,S_perp,S_perp_err,S_nn,S_nn_err\n";
    corr << "tau,r,G_perp,G_perp_err,G_nn,G_nn_err\n";
    nlohmann::json rows = nlohmann::json::array();
    auto num = [](double v) {
        return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
    };
    for (const auto& [k, fr] : frames) {
        const double tau = fr.tau.mean();
        csv << tau << "," << fr.tau.x.size();
        for (const Stat* s : {&fr.E, &fr.haff, &fr.xi, &fr.shear, &fr.contrast, &fr.flow})
            csv << "," << s->mean() << "," << s->error();
        csv << "\n";
        for (std::size_t b = 0; b < fr.k.size(); ++b)
            spec << tau << "," << fr.k[b] << "," << fr.s_perp[b].mean() << ","
                 << fr.s_perp[b].error() << "," << fr.s_nn[b].mean() << "," << fr.s_nn[b].error()
                 << "\n";
        for (std::size_t b = 0; b < fr.r.size(); ++b)
            corr << tau << "," << fr.r[b] << "," << fr.g_perp[b].mean() << ","
                 << fr.g_perp[b].error() << "," << fr.g_nn[b].mean() << "," << fr.g_nn[b].error()
                 << "\n";
        rows.push_back({{"tau", tau},
                        {"members", fr.tau.x.size()},
                        {"energy_ratio", num(fr.E.mean())},
                        {"energy_ratio_err", num(fr.E.error())},
                        {"haff_ratio", num(fr.haff.mean())},
                        {"xi", num(fr.xi.mean())},
                        {"xi_err", num(fr.xi.error())},
                        {"shear_fraction", num(fr.shear.mean())},
                        {"density_contrast", num(fr.contrast.mean())},
                        {"density_contrast_err", num(fr.contrast.error())}});
    }
    write_text_file(out / ("ensemble_" + tag + ".csv"), csv.str());
    write_text_file(out / ("ensemble_" + tag + "_spectra.csv"), spec.str());
    write_text_file(out / ("ensemble_" + tag + "_correlations.csv"), corr.str());
    return rows;
}

} // namespace

std::string run_ensemble(const EnsembleRequest& q) {
    prepare_output_directory(q.out);
    std::map<pid_t, long> member_of;
    std::vector<std::string> failures;
    long next = 0, done = 0;
    // Keep `parallel` members running until all have finished.
    std::vector<pid_t> live;
    auto start = [&](long r) {
        std::vector<std::string> sets = q.overrides;
        sets.push_back("run.realisations=1");
        sets.push_back("system.seed=" + std::to_string(q.seed + static_cast<std::uint64_t>(r)));
        const pid_t pid = start_run(q.scene_path, q.out / member_name(r), sets);
        member_of[pid] = r;
        live.push_back(pid);
    };
    bool interrupted = false;
    double peak_mb = 0; // the largest member's peak resident memory
    while (done < q.realisations) {
        while (!interrupted && next < q.realisations && static_cast<long>(live.size()) < q.parallel)
            start(next++);
        if (live.empty()) break;
        const ChildExit e = wait_child();
        if (e.pid < 0) break;
        peak_mb = std::max(peak_mb, e.peak_mb);
        auto it = std::find(live.begin(), live.end(), e.pid);
        if (it == live.end()) continue;
        live.erase(it);
        ++done;
        const long r = member_of[e.pid];
        if (e.code == 130) interrupted = true;
        if (e.code != 0)
            failures.push_back(member_name(r) + " (exit " + std::to_string(e.code) + ")");
        if (q.progress)
            std::fprintf(stderr, "granflow: ensemble: %ld of %ld realisations done%s\n", done,
                         q.realisations, e.code ? " (one failed)" : "");
    }
    if (!failures.empty()) {
        std::string list;
        for (const auto& f : failures) list += (list.empty() ? "" : ", ") + f;
        throw std::runtime_error("ensemble: realisation(s) " + list + " did not finish; see " +
                                 (q.out / "rNNN").string());
    }
    nlohmann::json summary = {
        {"kind", "ensemble"},
        {"run_kind", q.kind},
        {"realisations", q.realisations},
        {"seeds", {q.seed, q.seed + static_cast<std::uint64_t>(q.realisations) - 1}}};
    std::vector<std::string> particles, continuum;
    for (long r = 0; r < q.realisations; ++r) {
        const auto dir = q.out / member_name(r);
        if (q.kind == "particles") particles.push_back((dir / "particles.h5").string());
        if (q.kind == "continuum") continuum.push_back((dir / "continuum.h5").string());
        if (q.kind == "coupled") {
            particles.push_back((dir / "particles" / "particles.h5").string());
            continuum.push_back((dir / "continuum" / "continuum.h5").string());
        }
    }
    try {
        if (!particles.empty()) summary["particles"] = average(q.out, particles, "particles");
        if (!continuum.empty()) summary["continuum"] = average(q.out, continuum, "continuum");
    } catch (const InputError& e) {
        // A scene without field frames has nothing to average; the members are complete.
        summary["note"] = std::string("no ensemble analysis: ") + e.what();
    }
    const std::string text = summary.dump(2) + "\n";
    write_text_file(q.out / "summary.json", text);
    return text;
}

} // namespace granflow
