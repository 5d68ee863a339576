#include "tradeoff_command.hpp"

#include "child_run.hpp"

#include "granflow/analysis/field_file.hpp"
#include "granflow/analysis/frame_analysis.hpp"
#include "granflow/continuum/config.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/output.hpp"
#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

namespace granflow {

namespace {

struct Setting {
    std::string label;
    std::vector<std::string> sets;
    int grid = 0;
    double rtol = 0;
    int realisations = 1;
};

// What the error is measured on: per frame tau, E/E(0), xi, density contrast, S_perp(k).
struct Measures {
    std::vector<double> tau, E, xi, contrast;
    std::vector<std::vector<double>> k, s_perp;
};

Measures measure(const std::vector<std::string>& files) {
    // The mean over the files (ensemble members) frame by frame.
    Measures m;
    for (std::size_t i = 0; i < files.size(); ++i) {
        const auto f = analysis::open_field_file(files[i]);
        analysis::AnalysisOptions o;
        o.dr = f.L / f.M;
        o.model = f.model;
        for (std::size_t k = 0; k < f.frames(); ++k) {
            const auto a = analysis::analyse_frame(f.frame(k), o);
            if (i == 0) {
                m.tau.push_back(f.tau[k]);
                m.E.push_back(0);
                m.xi.push_back(0);
                m.contrast.push_back(0);
                m.k.push_back(a.S.k);
                m.s_perp.push_back(std::vector<double>(a.S.k.size(), 0.0));
            }
            if (k >= m.tau.size()) break;
            const double w = 1.0 / static_cast<double>(files.size());
            m.E[k] += w * std::exp(f.ln_energy_ratio[k]);
            m.xi[k] += w * a.xi; // NaN if any member has none
            m.contrast[k] += w * a.density_contrast;
            for (std::size_t b = 0; b < m.s_perp[k].size() && b < a.S.perp.size(); ++b)
                m.s_perp[k][b] += w * a.S.perp[b];
        }
    }
    return m;
}

struct Errors {
    double E = NAN, xi = NAN, contrast = NAN, s_perp = NAN;
};

// Largest relative differences at frames of equal tau (within tol), and the rms relative
// difference of S_perp over the shells both resolve, at the last common frame.
Errors compare(const Measures& a, const Measures& ref, double tol) {
    Errors e;
    double eE = 0, exi = -1, ec = 0;
    std::size_t last_a = 0, last_r = 0;
    bool any = false;
    for (std::size_t i = 0; i < a.tau.size(); ++i)
        for (std::size_t j = 0; j < ref.tau.size(); ++j) {
            if (std::abs(a.tau[i] - ref.tau[j]) > tol + 1e-9 * std::abs(ref.tau[j])) continue;
            any = true;
            eE = std::max(eE, std::abs(a.E[i] / ref.E[j] - 1));
            if (std::isfinite(a.xi[i]) && std::isfinite(ref.xi[j]))
                exi = std::max(exi, std::abs(a.xi[i] / ref.xi[j] - 1));
            ec = std::max(ec, std::abs(a.contrast[i] / ref.contrast[j] - 1));
            last_a = i;
            last_r = j;
        }
    if (!any) return e;
    e.E = eE;
    e.xi = exi >= 0 ? exi : NAN;
    e.contrast = ec;
    double s = 0;
    int n = 0;
    const auto& ka = a.k[last_a];
    const auto& kr = ref.k[last_r];
    for (std::size_t b = 0; b < ka.size(); ++b) {
        // The same shell in both, below half the coarser grid's largest shell (filter-free).
        if (b >= kr.size() || std::abs(ka[b] - kr[b]) > 1e-9 * kr[b]) break;
        if (b + 1 > std::min(ka.size(), kr.size()) / 2) break;
        const double x = a.s_perp[last_a][b] / ref.s_perp[last_r][b] - 1;
        s += x * x;
        ++n;
    }
    if (n > 0) e.s_perp = std::sqrt(s / n);
    return e;
}

std::string num(double x, const char* f = "%.3g") {
    if (!std::isfinite(x)) return "-";
    char b[32];
    std::snprintf(b, sizeof b, f, x);
    return b;
}

} // namespace

std::string run_tradeoff(const TradeoffOptions& o) {
    const Scene scene = Scene::from_file(o.scene, o.overrides);
    const std::string kind = scene.get_string("run.kind", "particles");
    const std::filesystem::path out =
        o.out_dir.empty() ? std::filesystem::path("out") /
                                ("tradeoff_" + std::filesystem::path(o.scene).stem().string())
                          : std::filesystem::path(o.out_dir);
    prepare_output_directory(out);

    std::vector<Setting> settings;
    if (kind == "continuum" || kind == "coupled") {
        // The scene's grid as the run would take it (a number, or the "auto" rule's).
        const int grid = continuum::read_continuum_config(scene).hydro.grid;
        auto grids = o.grids;
        if (grids.empty()) grids = {std::max(8, grid / 2), grid, 2 * grid};
        auto rtols = o.rtols;
        if (rtols.empty()) rtols = {1e-4, 1e-6};
        auto integrators = o.integrators;
        if (integrators.empty()) integrators = {scene.get_string("continuum.integrator", "imex4")};
        auto filters = o.filters;
        if (filters.empty()) filters = {scene.get_double("continuum.filter_order", 36.0)};
        for (int g : grids)
            for (double r : rtols)
                for (const auto& in : integrators)
                    for (double fo : filters) {
                        Setting s;
                        s.grid = g;
                        s.rtol = r;
                        s.label = "grid=" + std::to_string(g) + " rtol=" + num(r, "%.0e") + " " +
                                  in + " filter=" + num(fo, "%g");
                        s.sets = {"continuum.grid=" + std::to_string(g),
                                  "continuum.rtol=" + num(r, "%.3e"),
                                  "continuum.integrator=\"" + in + "\"",
                                  "continuum.filter_order=" + num(fo, "%g")};
                        settings.push_back(s);
                    }
    } else if (kind == "particles") {
        auto reals = o.realisations;
        if (reals.empty()) reals = {1, 2, 4};
        for (int r : reals) {
            if (r < 1) throw InputError("--realisations " + std::to_string(r) + ": must be >= 1");
            Setting s;
            s.realisations = r;
            s.label = "particles x" + std::to_string(r);
            s.sets = {"run.realisations=" + std::to_string(r), "run.parallel=1"};
            settings.push_back(s);
        }
    } else {
        scene.fail("run.kind", "unknown kind of run (known: particles, continuum, coupled)");
    }

    struct Result {
        double wall = 0, peak_mb = 0;
        int code = 0;
        std::filesystem::path dir;
    };
    std::vector<Result> results;
    for (std::size_t i = 0; i < settings.size(); ++i) {
        const auto dir = out / ("s" + std::to_string(i));
        std::vector<std::string> sets = o.overrides;
        sets.insert(sets.end(), settings[i].sets.begin(), settings[i].sets.end());
        const auto t0 = std::chrono::steady_clock::now();
        const ChildExit e = wait_child(start_run(o.scene, dir, sets));
        Result r;
        r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        r.peak_mb = e.peak_mb;
        r.code = e.code;
        r.dir = dir;
        // An ensemble's members are its parent's children: their peak is in its summary.
        std::ifstream in(dir / "summary.json");
        if (in) {
            try {
                const auto js = nlohmann::json::parse(in);
                if (js.contains("member_peak_rss_mb"))
                    r.peak_mb = std::max(r.peak_mb, js["member_peak_rss_mb"].get<double>());
            } catch (const nlohmann::json::exception&) {
            }
        }
        if (r.code == 2)
            throw InputError("tradeoff: " + settings[i].label + ": bad input (exit 2)");
        if (!o.quiet)
            std::fprintf(stderr, "granflow: tradeoff: %zu of %zu (%s): %.3g s%s\n", i + 1,
                         settings.size(), settings[i].label.c_str(), r.wall,
                         r.code ? " (failed)" : "");
        results.push_back(r);
    }

    // Outputs to measure, and the reference.
    auto files_of = [&](std::size_t i, bool particles) {
        std::vector<std::string> f;
        const auto& d = results[i].dir;
        if (kind == "continuum") f.push_back((d / "continuum.h5").string());
        if (kind == "coupled")
            f.push_back(
                (d / (particles ? "particles/particles.h5" : "continuum/continuum.h5")).string());
        if (kind == "particles") {
            if (settings[i].realisations == 1)
                f.push_back((d / "particles.h5").string());
            else
                for (int r = 0; r < settings[i].realisations; ++r) {
                    char m[16];
                    std::snprintf(m, sizeof m, "r%03d", r);
                    f.push_back((d / m / "particles.h5").string());
                }
        }
        return f;
    };
    std::size_t ref = 0;
    for (std::size_t i = 1; i < settings.size(); ++i) {
        if (results[i].code != 0) continue;
        const auto& a = settings[i];
        const auto& b = settings[ref];
        const bool finer = kind == "particles"
                               ? a.realisations > b.realisations
                               : (a.grid > b.grid || (a.grid == b.grid && a.rtol < b.rtol));
        if (finer || results[ref].code != 0) ref = i;
    }
    std::optional<Measures> reference;
    std::string ref_label;
    double tol = 1e-6;
    if (kind == "coupled") {
        reference = measure(files_of(0, true));
        ref_label = "the particles of the coupled run";
        tol = analysis::open_field_file(files_of(0, true)[0]).tau_resolution();
    } else if (results[ref].code == 0) {
        reference = measure(files_of(ref, false));
        ref_label = settings[ref].label;
        if (kind == "particles")
            tol = analysis::open_field_file(files_of(ref, false)[0]).tau_resolution();
    }

    std::vector<Errors> errors(settings.size());
    for (std::size_t i = 0; i < settings.size(); ++i) {
        if (results[i].code != 0 || !reference) continue;
        if (kind != "coupled" && i == ref) {
            errors[i] = Errors{0, 0, 0, 0};
            continue;
        }
        try {
            errors[i] = compare(measure(files_of(i, false)), *reference, tol);
        } catch (const InputError&) {
        }
    }
    // Per statistic: the coarsest cell (in sigma) at which it has converged, i.e. that grid
    // and every finer one with the same other settings within the tolerance of the reference.
    // For continuum scenes the reference is the finest grid, whose own error is unknown: a
    // statistic counts as resolved (usable for the Pareto front) only if the next coarser
    // grid's run agrees with it within the tolerance. The particles of a coupled run are the
    // truth: there every statistic is resolved, converged or not.
    constexpr std::size_t kStats = 4;
    const char* stat_names[kStats] = {"E", "xi", "contrast", "S_perp"};
    auto stat = [](const Errors& e, std::size_t s) {
        return s == 0 ? e.E : s == 1 ? e.xi : s == 2 ? e.contrast : e.s_perp;
    };
    double side = NAN; // the box side in sigma, from any output
    for (std::size_t i = 0; i < settings.size() && !std::isfinite(side); ++i)
        if (results[i].code == 0 && kind != "particles") try {
                side = analysis::open_field_file(files_of(i, false)[0]).L;
            } catch (const InputError&) {
            }
    auto same_but_grid = [&](std::size_t i, std::size_t j) {
        // Labels are "grid=N rest": equal rests, equal settings but the grid.
        const auto& a = settings[i].label;
        const auto& b = settings[j].label;
        return a.substr(a.find(' ')) == b.substr(b.find(' '));
    };
    std::vector<double> converged_cell(kStats, NAN);
    std::vector<bool> resolved(kStats, false);
    if (kind != "particles")
        for (std::size_t s = 0; s < kStats; ++s) {
            // Candidates: the reference's own family of grids (coupled: the first setting's).
            const std::size_t family = kind == "coupled" ? 0 : ref;
            std::vector<std::size_t> grids;
            for (std::size_t i = 0; i < settings.size(); ++i)
                if (same_but_grid(i, family)) grids.push_back(i);
            std::sort(grids.begin(), grids.end(), [&](std::size_t a, std::size_t b) {
                return settings[a].grid > settings[b].grid;
            });
            int coarsest = 0;
            for (std::size_t i : grids) {
                const double e = stat(errors[i], s);
                if (kind == "continuum" && i == ref) continue; // zero by construction
                if (results[i].code != 0 || !(e <= o.tolerance)) break;
                coarsest = settings[i].grid;
            }
            if (coarsest > 0) converged_cell[s] = side / coarsest;
            resolved[s] = kind == "coupled" || coarsest > 0;
        }
    else
        resolved = {true, true, true, true};
    // Pareto front on the wall time and the errors of the resolved statistics: no other
    // setting at most as dear and at most as far off in each of them (errors within 0.1 % of
    // each other count as equal: the same physics at another cost), and better in one.
    std::vector<bool> pareto(settings.size(), false);
    auto no_worse = [](double a, double b) { return a <= b * (1 + 1e-3) + 1e-15; };
    for (std::size_t i = 0; i < settings.size(); ++i) {
        if (!std::isfinite(errors[i].E)) continue;
        bool dominated = false;
        for (std::size_t j = 0; j < settings.size() && !dominated; ++j) {
            if (j == i || !std::isfinite(errors[j].E) || results[j].wall > results[i].wall)
                continue;
            bool all = true, better = results[j].wall < results[i].wall;
            for (std::size_t s = 0; s < kStats && all; ++s) {
                const double ei = stat(errors[i], s), ej = stat(errors[j], s);
                if (!resolved[s] || !std::isfinite(ei)) continue;
                if (!std::isfinite(ej) || !no_worse(ej, ei))
                    all = false;
                else if (ej < ei && !no_worse(ei, ej))
                    better = true;
            }
            dominated = all && better;
        }
        pareto[i] = !dominated;
    }
    // Steps and right-hand sides per collision time of each continuum run (its integrator
    // series, from its first series point to its last); nan for particle runs.
    struct Work {
        double steps = std::numeric_limits<double>::quiet_NaN(), rhs = steps;
    };
    std::vector<Work> work(settings.size());
    for (std::size_t i = 0; i < settings.size(); ++i) {
        if (kind == "particles") continue;
        const auto& d = results[i].dir;
        const auto path = kind == "coupled" ? d / "continuum" / "continuum.h5" : d / "continuum.h5";
        try {
            const auto g = h5::File::open(path.string()).root().group("observables/integrator");
            const auto tau = g.read_doubles("tau"), st = g.read_doubles("steps"),
                       rhs = g.read_doubles("rhs_evaluations");
            if (tau.size() >= 2 && tau.back() > tau.front()) {
                const double span = tau.back() - tau.front();
                work[i] = {(st.back() - st.front()) / span, (rhs.back() - rhs.front()) / span};
            }
        } catch (const h5::Error&) {
        }
    }
    std::ostringstream csv, table;
    csv << "setting,wall_seconds,peak_mb,exit,error_E,error_xi,error_contrast,error_S_perp,"
           "pareto,steps_per_tau,rhs_per_tau\n";
    table << "# granflow tradeoff: " << o.scene << " (" << kind << "), reference: " << ref_label
          << "\n";
    table << "| setting | wall s | steps per tau | RHS per tau | peak MB | error E | error xi | "
             "error contrast | error S_perp | Pareto |\n"
          << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < settings.size(); ++i) {
        const auto& r = results[i];
        const auto& e = errors[i];
        csv << '"' << settings[i].label << "\"," << r.wall << "," << r.peak_mb << "," << r.code
            << "," << e.E << "," << e.xi << "," << e.contrast << "," << e.s_perp << ","
            << (pareto[i] ? 1 : 0) << "," << work[i].steps << "," << work[i].rhs << "\n";
        table << "| " << settings[i].label << (r.code ? " (failed)" : "") << " | " << num(r.wall)
              << " | " << num(work[i].steps) << " | " << num(work[i].rhs) << " | " << num(r.peak_mb)
              << " | " << num(e.E) << " | " << num(e.xi) << " | " << num(e.contrast) << " | "
              << num(e.s_perp) << " | " << (pareto[i] ? "yes" : "") << " |\n";
    }
    if (kind != "particles") {
        table << "\nConverged (tolerance " << num(o.tolerance) << "; cell in sigma):";
        for (std::size_t s = 0; s < kStats; ++s)
            table << " " << stat_names[s] << " "
                  << (std::isfinite(converged_cell[s]) ? "at cells up to " + num(converged_cell[s])
                                                       : std::string("not on these grids"))
                  << (s + 1 < kStats ? ";" : ".");
        table << " The Pareto front uses the resolved ones.\n";
    }
    write_text_file(out / "tradeoff.csv", csv.str());
    write_text_file(out / "tradeoff.md", table.str());
    if (o.plot) {
        const std::string script = std::string(GRANFLOW_SOURCE_DIR) + "/scripts/plot_tradeoff.py";
        const std::string cmd =
            "/usr/bin/python3 '" + script + "' '" + out.string() + "' > /dev/null";
        if (std::system(cmd.c_str()) != 0)
            std::fprintf(stderr, "granflow: warning: plot not made (%s failed)\n", script.c_str());
    }
    return table.str();
}

} // namespace granflow
