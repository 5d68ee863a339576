#include "coupled_run.hpp"

#include "compare_command.hpp"
#include "granflow/continuum/continuum_run.hpp"
#include "granflow/interrupt.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/output.hpp"
#include "granflow/physics/gas_model.hpp"
#include "granflow/scene.hpp"

#include "particle_run.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace granflow {

std::string run_coupled(const Scene& scene, const std::filesystem::path& out, bool progress,
                        bool validate_only) {
    auto pc = particle::read_particle_config(scene);
    if (pc.walls.any())
        scene.fail("boundary.kind",
                   "coupled runs (particles handing their fields to the periodic continuum) "
                   "have no walls so far: run kind particles and kind continuum separately "
                   "(scripts/wall_profiles.py compares channels)");
    auto cc = continuum::read_continuum_config(scene);
    // The comparison is of cooling gases (the linear theory, Haff's law): checked now, not
    // after both instruments have run.
    if (!(pc.system.alpha < 1))
        scene.fail(scene.has("system.alpha") ? "system.alpha" : "system.epsilon",
                   "a coupled run compares cooling gases: alpha < 1");
    if (scene.has("continuum.initial.kind"))
        scene.fail("continuum.initial.kind",
                   "a coupled run starts the continuum from the particles (leave it out)");
    const double tau0 = scene.get_double("coupling.tau_0");
    if (!(tau0 >= 0 && tau0 < pc.tau_end))
        scene.fail("coupling.tau_0", "must lie in [0, run.tau_end)");
    // Optionally the continuum runs fluctuating from the particles' raw fields to
    // fluctuating_until and on deterministic (with the cluster closure) from its frame there,
    // filtered by coupling.filter (docs/tradeoff.md, "Fluctuating, then deterministic"): the
    // particles' own fluctuations carried through the linear growth, which the deterministic
    // equations cannot make, and the clustered state, which the fluctuating ones cannot reach.
    const bool chained = scene.has("coupling.fluctuating_until");
    double tau_switch = 0.0, switch_step = 0.0;
    std::string switch_noise;
    if (chained) {
        tau_switch = scene.get_double("coupling.fluctuating_until");
        if (!(tau_switch > tau0 && tau_switch < pc.tau_end))
            scene.fail("coupling.fluctuating_until", "must lie in (coupling.tau_0, run.tau_end)");
        if (cc.hydro.fluctuating)
            scene.fail("continuum.fluctuating",
                       "with coupling.fluctuating_until the continuum after it is the "
                       "deterministic one (leave continuum.fluctuating out)");
        switch_step = scene.get_double("coupling.fluctuating_step", 0.025);
        if (!(switch_step > 0 && switch_step < 1))
            scene.fail("coupling.fluctuating_step",
                       "must lie in (0, 1) (the fluctuating phase's fixed step, tau_H units)");
        // The fluctuating phase's noise (continuum.noise of that phase: the deterministic one
        // has none).
        switch_noise = scene.get_string("coupling.fluctuating_noise", "landau_lifshitz");
        try {
            physics::parse_noise(switch_noise, pc.system.dimension, pc.system.alpha);
        } catch (const std::invalid_argument& e) {
            scene.fail("coupling.fluctuating_noise", e.what());
        }
    } else {
        for (const char* key : {"coupling.fluctuating_step", "coupling.fluctuating_noise"})
            if (scene.has(key)) scene.fail(key, "is for coupling.fluctuating_until (a chain)");
    }
    // The hand-over's filter (handover_filter.hpp): by default a Gaussian of one cell, or
    // Wiener's at the switch of a chained run.
    const auto filter = continuum::read_handover_filter(
        scene, "coupling.filter",
        chained ? continuum::HandoverFilter::wiener : continuum::HandoverFilter::gaussian);
    const std::string filter_word = continuum::to_string(filter);
    const bool gaussian = filter == continuum::HandoverFilter::gaussian;
    if (!gaussian)
        for (const char* key : {"coupling.smoothing", "coupling.keep_unstable"})
            if (scene.has(key))
                scene.fail(key, "belongs to the Gaussian filter (coupling.filter = \"" +
                                    filter_word + "\")");
    const double cell = pc.system.L / cc.hydro.grid;
    const double smoothing = gaussian ? scene.get_double("coupling.smoothing", cell) : 0.0;
    if (!(smoothing >= 0)) scene.fail("coupling.smoothing", "must be >= 0 (a length in sigma)");
    const bool keep_unstable = gaussian && scene.get_bool("coupling.keep_unstable", false);
    if (scene.has("observables.fields_grid") && pc.observables.fields_grid != cc.hydro.grid)
        scene.fail("observables.fields_grid",
                   "must equal continuum.grid in a coupled run (or be left out)");
    // The hand-over coarse-grains the particles on the continuum's grid: with fewer particles
    // than cells there is no field to hand over (and a near-empty box runs on crossings).
    {
        double cells = 1.0;
        for (int k = 0; k < pc.system.dimension; ++k) cells *= cc.hydro.grid;
        if (static_cast<double>(pc.system.N) < cells)
            scene.fail("continuum.grid", std::to_string(cells) + " cells for " +
                                             std::to_string(pc.system.N) +
                                             " particles: a coupled run needs at least one "
                                             "particle per cell on average");
    }
    // The particles coarse-grain on the continuum's grid at every field tau and at tau_0.
    pc.observables.fields_grid = cc.hydro.grid;
    particle::check_field_frame_memory(scene, "continuum.grid", pc.system.dimension, cc.hydro.grid,
                                       pc.observables.fields_tau.size() + 2);
    auto& ft = pc.observables.fields_tau;
    ft.push_back(tau0);
    if (chained) ft.push_back(tau_switch); // the switch, compared with the fluctuating phase
    std::sort(ft.begin(), ft.end());
    ft.erase(std::unique(ft.begin(), ft.end(),
                         [](double a, double b) { return std::abs(a - b) < 1e-9; }),
             ft.end());
    // The continuum writes its first frame at the hand-over too.
    cc.fields_tau = ft;
    const auto frame =
        std::find_if(ft.begin(), ft.end(), [&](double t) { return std::abs(t - tau0) < 1e-9; }) -
        ft.begin();
    // The fluctuating phase's configuration: the scene's continuum with fluctuations, their
    // integrator and fixed step, and without the shock viscosity and the Knudsen limit (which
    // they refuse).
    std::optional<continuum::ContinuumConfig> fluct;
    if (chained) {
        auto o = scene.overrides();
        char step[64];
        std::snprintf(step, sizeof step, "continuum.fixed_step=%.17g", switch_step);
        for (const char* kv : {"continuum.fluctuating=true", "continuum.integrator=\"srk3\"",
                               "continuum.shock_viscosity=0", "continuum.knudsen_limit=0"})
            o.emplace_back(kv);
        o.emplace_back(step);
        o.emplace_back("continuum.noise=\"" + switch_noise + "\"");
        fluct = continuum::read_continuum_config(Scene::from_string(scene.text(), scene.name(), o));
        fluct->tau_end = tau_switch;
    }
    scene.finish();
    if (validate_only) return {};

    prepare_output_directory(out);
    if (progress)
        std::fprintf(stderr,
                     "granflow: coupled d=%d N=%lld L=%.6g phi=%.4g alpha=%.6g: particles to "
                     "tau=%.6g, continuum %d^d from tau=%.6g -> %s\n",
                     pc.system.dimension, static_cast<long long>(pc.system.N), pc.system.L,
                     pc.system.phi, pc.system.alpha, pc.tau_end, cc.hydro.grid, tau0,
                     out.string().c_str());
    const auto p_summary =
        particle::run_particles(scene, pc, particle::RunOptions{out / "particles", progress});
    // Interrupted during the particle phase: stop here (exit 130), nothing to hand over.
    if (interrupted()) return p_summary;
    // The particles reach tau_0 to within one collision: the continuum's first frame is
    // where they actually coarse-grained.
    try {
        auto f = h5::File::open((out / "particles" / "particles.h5").string());
        cc.fields_tau[static_cast<std::size_t>(frame)] =
            f.root().group("fields").read_doubles("tau").at(static_cast<std::size_t>(frame));
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("coupled: the particles' hand-over frame: ") +
                                 e.what());
    }
    const std::string particles_h5 = (out / "particles" / "particles.h5").string();
    cc.initial.kind = continuum::InitialKind::file;
    cc.initial.path = particles_h5;
    cc.initial.frame = static_cast<std::int64_t>(frame);
    cc.initial.smoothing = smoothing;
    cc.initial.keep_unstable = keep_unstable;
    cc.initial.filter = filter;
    // A continuum that stops early (its message says where and why) keeps its frames; the
    // comparison is made on those, and the run then fails with the continuum's message.
    std::string c_summary, f_summary, continuum_error;
    auto run_phase = [&](const continuum::ContinuumConfig& config, const std::filesystem::path& dir,
                         std::string& summary) {
        try {
            summary = continuum::run_continuum(config, dir, progress);
        } catch (const InputError&) {
            throw;
        } catch (const std::runtime_error& e) {
            continuum_error = e.what();
            std::ifstream in(dir / "summary.json");
            std::stringstream ss;
            ss << in.rdbuf();
            summary = ss.str();
        }
    };
    // One comparison of the whole continuum (a chain's fluctuating phase as the earlier one:
    // its hand-over frame is always in common with the particles).
    auto compare = [&](const std::filesystem::path& dir, const std::string& earlier) {
        CompareOptions co;
        co.particles = particles_h5;
        co.continuum = (dir / "continuum.h5").string();
        co.continuum_earlier = earlier;
        co.out_dir = (out / "compare").string();
        co.quiet = !progress;
        try {
            run_compare(co);
        } catch (const InputError& e) {
            if (continuum_error.empty()) throw;
            continuum_error += std::string("; no comparison: ") + e.what();
        }
    };
    if (fluct) {
        // From the raw fields to the switch (a frame there), then on from that frame.
        auto& f = *fluct;
        f.initial = cc.initial;
        f.initial.smoothing = 0.0;
        f.initial.keep_unstable = false;
        f.initial.filter = continuum::HandoverFilter::gaussian;
        f.fields_tau.clear();
        for (double t : cc.fields_tau)
            if (t < tau_switch - 1e-9) f.fields_tau.push_back(t);
        f.fields_tau.push_back(tau_switch);
        continuum::check_initial_file(f);
        const auto dir = out / "continuum_fluctuating";
        run_phase(f, dir, f_summary);
        if (!continuum_error.empty()) {
            compare(dir, ""); // stopped before the switch
        } else {
            cc.initial.kind = continuum::InitialKind::continuum;
            cc.initial.path = (dir / "continuum.h5").string();
            cc.initial.frame = -1; // the switch
            // Its first frame at its start, the switch frame's tau (up to one fixed step
            // past tau_switch), then the scene's later ones.
            std::vector<double> later;
            try {
                auto file = h5::File::open(cc.initial.path);
                later.push_back(file.root().group("fields").read_doubles("tau").back());
            } catch (const std::exception& e) {
                throw std::runtime_error(std::string("coupled: the switch frame: ") + e.what());
            }
            for (double t : cc.fields_tau)
                if (t > later.front() + 1e-9) later.push_back(t);
            cc.fields_tau = later;
        }
    }
    if (continuum_error.empty()) {
        continuum::check_initial_file(cc);
        run_phase(cc, out / "continuum", c_summary);
        compare(out / "continuum",
                fluct ? (out / "continuum_fluctuating" / "continuum.h5").string() : "");
    }
    nlohmann::json s = {
        {"kind", "coupled"},
        {"tau_0", tau0},
        {"filter", filter_word},
        {"smoothing", smoothing},
        {"keep_unstable", keep_unstable},
        {"particles", nlohmann::json::parse(p_summary)},
        {"continuum", c_summary.empty() ? nlohmann::json() : nlohmann::json::parse(c_summary)},
        {"report", (out / "compare" / "report.md").string()}};
    if (fluct) {
        s["fluctuating_until"] = tau_switch;
        s["fluctuating_step"] = switch_step;
        s["fluctuating_noise"] = switch_noise;
        s["continuum_fluctuating"] = nlohmann::json::parse(f_summary);
        if (c_summary.empty()) s.erase("continuum"); // the chain stopped before the switch
    }
    if (!continuum_error.empty()) s["error"] = continuum_error;
    const std::string text = s.dump(2) + "\n";
    write_text_file(out / "summary.json", text);
    if (!continuum_error.empty()) throw std::runtime_error(continuum_error);
    return text;
}

} // namespace granflow
