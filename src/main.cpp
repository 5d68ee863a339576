// granflow: the command-line driver. It reads a scene, hands it to the module its run.kind
// names, and reports errors on one line (exit 2 for bad input, 1 for a failed run).

#include "analyze_command.hpp"
#include "compare_command.hpp"
#include "dispersion_command.hpp"
#include "granflow/interrupt.hpp"
#include "granflow/output.hpp"
#include "granflow/parallel/communicator.hpp"
#include "granflow/scene.hpp"
#include "granflow/version.hpp"
#include "noise_command.hpp"
#include "viscosity_command.hpp"

#include "granflow/continuum/config.hpp"
#include "granflow/continuum/continuum_run.hpp"
#include "granflow/continuum/wall_run.hpp"

#include "coupled_run.hpp"
#include "ensemble_run.hpp"
#include "particle_run.hpp"
#include "tradeoff_command.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <thread>

namespace {

// A restart or a particle frame must not be read from the directory the run replaces.
void refuse_source_inside(const std::filesystem::path& out, const std::string& source) {
    std::error_code ec;
    const auto o = std::filesystem::weakly_canonical(out, ec).string() + "/";
    const auto f = std::filesystem::weakly_canonical(source, ec).string();
    if (!ec && f.compare(0, o.size(), o) == 0)
        throw granflow::InputError("continuum.initial.path = \"" + source +
                                   "\": lies inside --out " + out.string() +
                                   ", which the run would replace: choose another --out");
}

int run_scene(const std::string& scene_path, const std::string& out_dir,
              const std::vector<std::string>& overrides, bool quiet) {
    namespace continuum = granflow::continuum;
    const granflow::Scene scene = granflow::Scene::from_file(scene_path, overrides);
    const std::string kind = scene.get_string("run.kind", "particles");
    std::filesystem::path out =
        out_dir.empty() ? std::filesystem::path("out") / std::filesystem::path(scene_path).stem()
                        : std::filesystem::path(out_dir);
    const auto realisations = scene.get_int("run.realisations", 1);
    if (realisations < 1 || realisations > 10000)
        scene.fail("run.realisations", "must lie in [1, 10000]");
    const auto cores = static_cast<std::int64_t>(std::max(1u, std::thread::hardware_concurrency()));
    const auto parallel = scene.get_int("run.parallel", cores);
    if (parallel < 1) scene.fail("run.parallel", "must be >= 1");
    // The whole scene is read and checked before any work starts; `work` then runs it.
    std::function<std::string()> work;
    const auto& world = granflow::parallel::Communicator::world();
    if (world.distributed() &&
        (kind != "continuum" || continuum::has_walls(scene) || realisations > 1))
        scene.fail("run.kind", std::string(realisations > 1 ? "with run.realisations > 1: " : "") +
                                   (continuum::has_walls(scene) ? "between walls: " : "") +
                                   "only single periodic continuum runs go on several ranks "
                                   "(mpirun -np " +
                                   std::to_string(world.size()) + "); run it on one");
    // On several ranks rank 0 speaks and writes; the others compute.
    if (!world.root()) quiet = true;
    if (realisations > 1) {
        // Check the whole scene here once, then run the members as separate processes.
        if (kind == "particles")
            (void)granflow::particle::read_particle_config(scene);
        else if (kind == "continuum" && continuum::has_walls(scene))
            (void)continuum::read_wall_continuum_config(scene);
        else if (kind == "continuum")
            (void)continuum::read_continuum_config(scene);
        else if (kind == "coupled")
            (void)granflow::run_coupled(scene, out, false, true);
        else
            scene.fail("run.kind", "unknown kind of run (known: particles, continuum, coupled)");
        scene.finish();
        granflow::EnsembleRequest q;
        q.scene_path = scene_path;
        q.overrides = overrides;
        q.out = out;
        q.kind = kind;
        q.realisations = realisations;
        q.parallel = parallel;
        q.seed = static_cast<std::uint64_t>(scene.get_int("system.seed", 1));
        q.progress = !quiet;
        work = [q] { return granflow::run_ensemble(q); };
    } else if (kind == "particles") {
        const auto config = granflow::particle::read_particle_config(scene);
        scene.finish();
        if (!quiet)
            std::fprintf(
                stderr,
                "granflow: particles d=%d N=%lld L=%.6g phi=%.4g alpha=%.6g to tau=%.6g -> %s\n",
                config.system.dimension, static_cast<long long>(config.system.N), config.system.L,
                config.system.phi, config.system.alpha, config.tau_end, out.string().c_str());
        work = [&scene, config, out, quiet] {
            return granflow::particle::run_particles(scene, config, {out, !quiet});
        };
    } else if (kind == "continuum" && continuum::has_walls(scene)) {
        const auto config = continuum::read_wall_continuum_config(scene);
        scene.finish();
        if (!quiet)
            std::fprintf(
                stderr,
                "granflow: continuum with walls (%s) L=%.6g phi=%.4g alpha=%.6g grid=%dx%d "
                "%s to tau=%.6g -> %s\n",
                config.hydro.walls.kind.c_str(), config.system.L, config.system.phi,
                config.system.alpha, config.hydro.grid[0], config.hydro.grid[1],
                continuum::to_string(config.integrator.method).c_str(), config.tau_end,
                out.string().c_str());
        work = [config, out, quiet] { return continuum::run_wall_continuum(config, out, !quiet); };
    } else if (kind == "continuum") {
        const auto config = continuum::read_continuum_config(scene);
        scene.finish();
        if (!config.initial.path.empty()) refuse_source_inside(out, config.initial.path);
        if (!quiet)
            std::fprintf(stderr,
                         "granflow: continuum d=%d L=%.6g phi=%.4g alpha=%.6g grid=%d %s to "
                         "tau=%.6g -> %s\n",
                         config.system.dimension, config.system.L, config.system.phi,
                         config.system.alpha, config.hydro.grid,
                         continuum::to_string(config.integrator.method).c_str(), config.tau_end,
                         out.string().c_str());
        work = [config, out, quiet] { return continuum::run_continuum(config, out, !quiet); };
    } else if (kind == "coupled") {
        (void)granflow::run_coupled(scene, out, false, true);
        work = [&scene, out, quiet] { return granflow::run_coupled(scene, out, !quiet); };
    } else {
        scene.fail("run.kind", "unknown kind of run (known: particles, continuum, coupled)");
    }
    if (!world.root()) {
        (void)work();
        return 0;
    }
    // The last complete output in `out` survives a run that stops early or is killed.
    granflow::OutputGuard guard(out);
    auto keep_previous = [&] {
        const auto partial = guard.finish(false);
        if (!partial.empty())
            std::fprintf(stderr,
                         "granflow: the run did not reach its end: its outputs are in %s; %s "
                         "keeps the previous complete output\n",
                         partial.string().c_str(), out.string().c_str());
    };
    std::string summary;
    try {
        summary = work();
    } catch (...) {
        keep_previous();
        throw;
    }
    if (granflow::interrupted())
        keep_previous();
    else
        (void)guard.finish(true);
    if (!quiet) std::cout << summary;
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    granflow::parallel::Session mpi(argc, argv); // MPI when started by mpirun
    if (std::string why; granflow::parallel::Session::launched_without_mpi(why)) {
        if (!why.empty()) std::fprintf(stderr, "granflow: error: %s\n", why.c_str());
        return 2;
    }
    CLI::App app{"granflow: freely cooling granular gases, particles and continuum"};
    app.set_version_flag("--version", granflow::kVersion);
    app.require_subcommand(1);

    auto* run = app.add_subcommand("run", "run a scene (TOML)");
    std::string scene_path, out_dir;
    std::vector<std::string> overrides;
    bool quiet = false;
    run->add_option("scene", scene_path, "scene file")->required();
    run->add_option("--out", out_dir, "output directory (default out/<scene name>)");
    run->add_option("--set", overrides, "override a scene key: section.key=value")
        ->take_all()
        ->allow_extra_args(false);
    run->add_flag("--quiet", quiet, "no progress line, no summary on stdout");

    auto* dispersion = app.add_subcommand(
        "dispersion", "linear theory around the HCS: z_mu(q), thresholds, box onset times");
    granflow::DispersionOptions disp;
    double box_side = 0.0;
    bool no_plot = false;
    dispersion->add_option("--dim", disp.dimension, "dimension (2 or 3)")->required();
    dispersion->add_option("--phi", disp.phi, "volume fraction")->required();
    dispersion->add_option("--alpha", disp.alpha, "restitution coefficient")->required();
    dispersion->add_option("--L", box_side, "box side: also q_m, onset and transition times");
    dispersion->add_option("--transport", disp.transport,
                           "elastic_enskog (default), garzo_dufty or dilute");
    dispersion->add_option("--out", disp.out_dir, "directory for dispersion.csv/.png");
    dispersion->add_option("--spectra-tau", disp.spectra_tau,
                           "with --L: the noisy linear theory's S_nn, S_par, S_perp over "
                           "equilibrium after this tau (--json: noisy_spectra)");
    dispersion->add_option("--shells", disp.shells, "shells k = 2 pi m/L for --spectra-tau (16)");
    dispersion->add_option("--noise", disp.noise,
                           "--spectra-tau's noise: landau_lifshitz (default) or granular (the "
                           "particles' measured stress noise)");
    dispersion->add_flag("--json", disp.json, "print one JSON object instead of the table");
    dispersion->add_flag("--no-plot", no_plot, "skip the PNG");
    dispersion->add_flag("--quiet", disp.quiet, "print nothing but errors");

    auto* viscosity = app.add_subcommand(
        "viscosity", "the particles' shear viscosity against Enskog's, from decaying shear modes");
    granflow::ViscosityOptions visc;
    viscosity->add_option("--phi", visc.phis, "area fractions of elastic hard disks")
        ->required()
        ->delimiter(',');
    viscosity->add_option("--runs", visc.runs, "independent runs per area fraction (12)");
    viscosity->add_option("--n", visc.n, "disks per run (2500)");
    viscosity->add_option("--amplitude", visc.amplitude, "mode amplitude U in sqrt(T/m) (0.5)");
    viscosity->add_option("--melt", visc.melt, "collisions per particle before the modes (400)");
    viscosity->add_option("--seed", visc.seed, "seed of the first run (1)");
    viscosity->add_flag("--json", visc.json, "print one JSON object instead of the table");
    viscosity->add_flag("--quiet", visc.quiet, "print nothing but errors");

    auto* noise = app.add_subcommand(
        "noise", "the particles' transverse-velocity noise in the HCS against Landau-Lifshitz's");
    granflow::NoiseOptions nse;
    noise->add_option("--alpha", nse.alphas, "restitution coefficients")
        ->required()
        ->delimiter(',');
    noise->add_option("--phi", nse.phis, "area fractions")->required()->delimiter(',');
    noise->add_option("--runs", nse.runs, "independent runs per point (4)");
    noise->add_option("--n", nse.n, "disks per run (0: from --k-over-kperp)");
    noise->add_option("--k-over-kperp", nse.k_over_kperp,
                      "the box's 2 pi/L over the linear theory's k_perp* (1.6)");
    noise->add_option("--length", nse.length, "collisions per particle measured per run (4000)");
    noise->add_option("--relax", nse.relax, "inelastic collisions per particle before (200)");
    noise->add_option("--fit-from", nse.fit_from, "decay fitted where C/C(0) < this (0.8)");
    noise->add_option("--fit-to", nse.fit_to, "... and above this (0.25)");
    noise->add_option("--seed", nse.seed, "seed of the first run (1)");
    noise->add_flag("--json", nse.json, "print one JSON object instead of the table");
    noise->add_flag("--quiet", nse.quiet, "print nothing but errors");

    auto* analyze = app.add_subcommand(
        "analyze", "correlations, spectra, vortex size, shear indicator of a run's field frames");
    granflow::AnalyzeOptions an;
    analyze->add_option("file", an.file, "particles.h5 or continuum.h5")->required();
    analyze->add_option("--tau", an.taus, "analyse the frames nearest to these tau")->take_all();
    analyze->add_option("--bin", an.bin, "correlation bin width in sigma (default: grid spacing)");
    analyze->add_option("--dense-threshold", an.dense_threshold,
                        "dense cells: n above this multiple of the mean (default 2)");
    analyze->add_option("--out", an.out_dir, "output directory (default beside the file)");
    analyze->add_flag("--json", an.json, "print one JSON object");
    analyze->add_flag("--quiet", an.quiet, "print nothing but errors");

    auto* compare = app.add_subcommand(
        "compare", "particles against continuum at equal tau: report.md, CSVs and plots");
    granflow::CompareOptions cmp;
    bool cmp_no_plot = false;
    compare->add_option("particles", cmp.particles, "particles.h5")->required();
    compare->add_option("continuum", cmp.continuum, "continuum.h5")->required();
    compare->add_option("--out", cmp.out_dir, "output directory (default beside the files)");
    compare->add_option("--earlier", cmp.continuum_earlier,
                        "an earlier phase of the continuum (a chained run's "
                        "continuum_fluctuating/continuum.h5), compared up to its start");
    compare->add_flag("--no-plot", cmp_no_plot, "skip the PNGs");
    compare->add_flag("--quiet", cmp.quiet, "print nothing but errors");

    auto* tradeoff = app.add_subcommand(
        "tradeoff", "the speed-accuracy trade of a scene: runs, costs, errors, Pareto front");
    granflow::TradeoffOptions tr;
    bool tr_no_plot = false;
    tradeoff->add_option("scene", tr.scene, "scene file")->required();
    tradeoff->add_option("--out", tr.out_dir, "output directory (default out/tradeoff_<scene>)");
    tradeoff->add_option("--set", tr.overrides, "override a scene key for every setting")
        ->take_all()
        ->allow_extra_args(false);
    tradeoff->add_option("--grids", tr.grids, "continuum.grid values")->delimiter(',');
    tradeoff->add_option("--rtols", tr.rtols, "continuum.rtol values")->delimiter(',');
    tradeoff->add_option("--integrators", tr.integrators, "continuum.integrator values")
        ->delimiter(',');
    tradeoff->add_option("--filters", tr.filters, "continuum.filter_order values")->delimiter(',');
    tradeoff->add_option("--realisations", tr.realisations, "particle ensemble sizes")
        ->delimiter(',');
    tradeoff
        ->add_option("--tolerance", tr.tolerance,
                     "relative error within which a statistic counts as converged (default 0.1)")
        ->check(CLI::Range(1e-6, 10.0));
    tradeoff->add_flag("--no-plot", tr_no_plot, "skip the PNG");
    tradeoff->add_flag("--quiet", tr.quiet, "no progress lines");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    }
    try {
        if (*run) {
            granflow::install_interrupt_handlers();
            const int code = run_scene(scene_path, out_dir, overrides, quiet);
            if (granflow::interrupted()) {
                std::fprintf(
                    stderr,
                    "granflow: interrupted: outputs written up to the last completed step\n");
                return 130;
            }
            return code;
        }
        if (*analyze) {
            if (analyze->count("--bin") && !(an.bin > 0))
                throw granflow::InputError("--bin " + std::to_string(an.bin) +
                                           ": must be a positive width in sigma");
            return granflow::run_analyze(an);
        }
        if (*tradeoff) {
            tr.plot = !tr_no_plot;
            const std::string table = granflow::run_tradeoff(tr);
            std::cout << table;
            return 0;
        }
        if (*compare) {
            cmp.plot = !cmp_no_plot;
            const std::string report = granflow::run_compare(cmp);
            if (!cmp.quiet) std::cout << report;
            return 0;
        }
        if (*viscosity) return granflow::run_viscosity(visc);
        if (*noise) return granflow::run_noise(nse);
        if (*dispersion) {
            if (dispersion->count("--L")) disp.L = box_side;
            disp.plot = !no_plot;
            return granflow::run_dispersion(disp);
        }
    } catch (const granflow::parallel::SilentError& e) {
        return e.code; // rank 0 says why
    } catch (const granflow::InputError& e) {
        if (granflow::parallel::Communicator::world().root())
            std::fprintf(stderr, "granflow: error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        if (granflow::parallel::Communicator::world().root())
            std::fprintf(stderr, "granflow: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
