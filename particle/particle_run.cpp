#include "particle_run.hpp"

#include "initial_state.hpp"
#include "observables.hpp"

#include "granflow/interrupt.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/io/xdmf.hpp"
#include "granflow/output.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/progress.hpp"
#include "granflow/random.hpp"
#include "granflow/version.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

namespace granflow::particle {

namespace {

std::vector<double> sorted_tau_list(const Scene& scene, const std::string& key, double tau_end) {
    auto list = scene.get_doubles(key, {});
    for (double t : list)
        if (!(t >= 0 && t <= tau_end)) scene.fail(key, "every tau must lie in [0, run.tau_end]");
    std::sort(list.begin(), list.end());
    return list;
}

} // namespace

void check_field_frame_memory(const Scene& scene, const std::string& key, int dimension, int grid,
                              std::size_t frames) {
    double bytes = 8.0 * (dimension + 3) * static_cast<double>(frames);
    for (int k = 0; k < dimension; ++k) bytes *= grid;
    if (bytes > 8.0 * (1u << 30))
        scene.fail(key, "the field frames on this grid would take " +
                            std::to_string(bytes / (1u << 30)) + " GiB (at most 8)");
}

ParticleConfig read_particle_config(const Scene& scene) {
    ParticleConfig c;
    c.system = read_system(scene, true);
    c.tau_end = read_tau_end(scene);

    c.equilibration = scene.get_double("particles.equilibration", 10.0);
    if (!(c.equilibration >= 0 && c.equilibration <= 1e6))
        scene.fail("particles.equilibration", "must lie in [0, 1e6] collisions per particle");
    c.engine.alpha = c.system.alpha;
    c.engine.tc = scene.get_double("particles.tc", 0.0);
    if (!(c.engine.tc >= 0)) scene.fail("particles.tc", "TC duration must be >= 0 (0: off)");
    c.engine.tc_relative = scene.get_bool("particles.tc_relative", false);
    c.walls = read_walls(scene, c.system.dimension);
    c.engine.walls = c.walls.axes;
    c.engine.wall_temperature = c.walls.temperature;
    c.engine.wall_seed = c.system.seed * 0x9E3779B97F4A7C15ull + 5;
    c.engine.rescale_factor = scene.get_double("particles.rescale_factor", 16.0);
    if (!(c.engine.rescale_factor > 1 && c.engine.rescale_factor < 1e100))
        scene.fail("particles.rescale_factor", "must lie in (1, 1e100)");
    c.engine.cell_width = scene.get_double("particles.cell_width", 0.0);
    if (!(c.engine.cell_width == 0 || c.engine.cell_width >= 1))
        scene.fail("particles.cell_width", "must be 0 (automatic) or >= 1 (sigma)");
    {
        // The neighbour cells the engine starts with (about sqrt(2) sigma wide in 2D, sigma in
        // 3D, or the given width) must fit in memory: a gas this dilute is refused, not
        // allocated.
        const double width = c.engine.cell_width > 0
                                 ? c.engine.cell_width
                                 : (c.system.dimension == 2 ? std::sqrt(2.0) : 1.0);
        const double cells = std::pow(c.system.L / width, c.system.dimension);
        if (cells > 1e8)
            scene.fail(scene.has("system.phi") ? "system.phi" : "system.L",
                       "a box of " + std::to_string(c.system.L) + " sigma needs " +
                           std::to_string(cells) +
                           " neighbour cells (at most 1e8): too dilute for this engine (raise "
                           "phi or N, or set particles.cell_width)");
    }
    c.engine.sort_interval = scene.get_double("particles.sort_interval", 0.0);

    auto& o = c.observables;
    o.series_dtau = scene.get_double("observables.series_dtau", std::max(c.tau_end / 200.0, 1e-3));
    check_series_spacing(scene, c.tau_end, o.series_dtau);
    o.histogram_tau = sorted_tau_list(scene, "observables.histogram_tau", c.tau_end);
    o.histogram_bins = static_cast<int>(scene.get_int("observables.histogram_bins", 100));
    if (o.histogram_bins < 1 || o.histogram_bins > 100000)
        scene.fail("observables.histogram_bins", "must lie in [1, 100000]");
    o.histogram_range = scene.get_double("observables.histogram_range", 5.0);
    if (!(o.histogram_range > 0)) scene.fail("observables.histogram_range", "must be positive");
    o.fields_tau = sorted_tau_list(scene, "observables.fields_tau", c.tau_end);
    o.fields_grid = static_cast<int>(scene.get_int("observables.fields_grid", 32));
    if (o.fields_grid < 1 || o.fields_grid > 8192)
        scene.fail("observables.fields_grid", "must lie in [1, 8192]");
    // The periodic analysis (structure factors, correlations) needs the Nyquist mode.
    if (!c.walls.any() && o.fields_grid % 2)
        scene.fail("observables.fields_grid",
                   "must be even in a periodic box (the analysis needs the Nyquist mode)");
    // Cells far below sigma hold no particle; and the frames must fit in memory.
    if (c.system.L / o.fields_grid < 0.25)
        scene.fail(
            "observables.fields_grid",
            "cells of " + std::to_string(c.system.L / o.fields_grid) +
                " sigma: coarse-graining needs cells of at least sigma/4 (L/4 cells a side)");
    check_field_frame_memory(scene, "observables.fields_grid", c.system.dimension, o.fields_grid,
                             o.fields_tau.size() + 1);
    o.fields_kernel = scene.get_string("observables.fields_kernel", "bin");
    if (o.fields_kernel != "bin" && o.fields_kernel != "cic")
        scene.fail("observables.fields_kernel", "must be \"bin\" or \"cic\"");
    o.snapshot_tau = sorted_tau_list(scene, "observables.snapshot_tau", c.tau_end);
    return c;
}

namespace {

// Collision count at which tau = 2C/N first reaches `tau`.
std::uint64_t collisions_at(double tau, std::int64_t N) {
    return static_cast<std::uint64_t>(std::ceil(tau * static_cast<double>(N) / 2.0 - 1e-9));
}

// A list of observation instants consumed in order.
struct Schedule {
    std::vector<std::uint64_t> at;
    std::size_t next = 0;
    std::uint64_t pending() const {
        return next < at.size() ? at[next] : std::numeric_limits<std::uint64_t>::max();
    }
    bool due(std::uint64_t c) {
        bool hit = false;
        while (next < at.size() && at[next] <= c) {
            ++next;
            hit = true;
        }
        return hit;
    }
};

Schedule make_schedule(const std::vector<double>& taus, std::int64_t N) {
    Schedule s;
    for (double t : taus) s.at.push_back(collisions_at(t, N));
    return s;
}

struct TimeSeries {
    std::vector<std::int64_t> step;
    std::vector<double> time, tau, energy_ratio, ln_energy_ratio, momentum, a2;
    std::vector<double> wall_energy, wall_impulse; // 2d values per point (closed boxes)
    std::vector<std::int64_t> tc_collisions;
};

template <int D>
class ParticleRun {
  public:
    ParticleRun(const Scene& scene, const ParticleConfig& config, const RunOptions& options)
        : scene_(scene), config_(config), options_(options), rng_(config.system.seed) {}

    std::string run();

  private:
    void prepare();
    void record_series();
    void write_histogram(h5::Group& obs);
    void write_fields(h5::Group& root);
    void write_snapshot(h5::Group& root);
    std::string describe_snapshots(h5::Group& root); // particles.xdmf's text
    void write_metadata(h5::Group& root);
    void write_series(h5::Group& root);
    double tau() const {
        return 2.0 * static_cast<double>(engine_->collisions()) /
               static_cast<double>(config_.system.N);
    }

    const Scene& scene_;
    const ParticleConfig& config_;
    const RunOptions& options_;
    Random rng_;
    std::optional<Engine<D>> engine_;
    TimeSeries series_;
    std::optional<h5::Series> hist_step_, hist_time_, hist_tau_, hist_comp_, hist_speed_;
    std::optional<h5::Series> field_step_, field_time_, field_tau_, field_lnE_, field_n_, field_g_,
        field_e_, field_T_;
    std::optional<h5::Series> snap_step_, snap_time_, snap_r_, snap_vstep_, snap_vtime_, snap_v_,
        snap_tau_, snap_tau_step_, snap_tau_time_, snap_edges_, snap_estep_, snap_etime_;
    std::vector<double> snap_taus_;
};

template <int D>
void ParticleRun<D>::prepare() {
    const auto& s = config_.system;
    std::vector<Vec<D>> r;
    try {
        // With walls the centres fill [0.5, L - 0.5]: drawn in a periodic box of side L - 1
        // (no pair closer than sigma there, hence none here) and shifted by 0.5; the engine's
        // box is L + 1 across the walls, its last sigma the empty gap behind them. Along a
        // channel's periodic axes this leaves an empty strip one sigma wide, which the
        // elastic equilibration fills.
        if (config_.walls.any()) {
            r = random_positions<D>(static_cast<std::size_t>(s.N), s.L - 1.0, rng_);
            for (auto& x : r)
                for (int k = 0; k < D; ++k) x[k] += 0.5;
        } else {
            r = random_positions<D>(static_cast<std::size_t>(s.N), s.L, rng_);
        }
    } catch (const std::invalid_argument& e) {
        scene_.fail(scene_.has("system.phi") ? "system.phi" : "system.L", e.what());
    }
    auto v = maxwellian_velocities<D>(static_cast<std::size_t>(s.N), 1.0, rng_);
    EngineOptions eq = config_.engine;
    eq.alpha = 1.0; // equilibrate elastically (docs/physics.md section 1)
    try {
        engine_.emplace(s.L, r, v, eq);
    } catch (const std::invalid_argument& e) {
        scene_.fail("system.L", e.what());
    }
    const auto eq_collisions = static_cast<std::uint64_t>(
        std::llround(config_.equilibration * static_cast<double>(s.N) / 2.0));
    // In chunks of one collision per particle, so that a signal is honoured during a long
    // equilibration too.
    const auto chunk = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(s.N) / 2);
    for (std::uint64_t done = 0; done < eq_collisions && !interrupted();) {
        done = std::min(eq_collisions, done + chunk);
        if (!engine_->run_until_collisions(done))
            throw std::runtime_error("equilibration: no collisions happen (particles at rest?)");
    }
    engine_->set_alpha(s.alpha);
    engine_->reset_clock(); // t = 0, tau = 0, E(0) = E
}

template <int D>
void ParticleRun<D>::record_series() {
    engine_->refresh_energy();
    double v2 = 0, v4 = 0;
    engine_->velocity_moments(v2, v4);
    auto& ts = series_;
    ts.step.push_back(static_cast<std::int64_t>(engine_->collisions()));
    ts.time.push_back(static_cast<double>(engine_->time()));
    ts.tau.push_back(tau());
    ts.energy_ratio.push_back(engine_->energy_ratio());
    ts.ln_energy_ratio.push_back(engine_->ln_energy_ratio());
    const auto g = engine_->total_momentum();
    for (int k = 0; k < D; ++k) ts.momentum.push_back(g[k]);
    ts.a2.push_back(sonine_a2_from_moments(D, v2, v4));
    ts.tc_collisions.push_back(static_cast<std::int64_t>(engine_->statistics().tc_collisions));
    for (int w = 0; w < config_.wall_count(); ++w) {
        ts.wall_energy.push_back(engine_->statistics().wall_energy[static_cast<std::size_t>(w)]);
        ts.wall_impulse.push_back(engine_->statistics().wall_impulse[static_cast<std::size_t>(w)]);
    }
}

template <int D>
void ParticleRun<D>::write_histogram(h5::Group& root) {
    const auto& o = config_.observables;
    const auto h =
        velocity_histogram<D>(engine_->velocities(), o.histogram_bins, o.histogram_range);
    if (!hist_comp_) {
        auto g = root.group("observables/velocity_distribution");
        g.attribute("range", o.histogram_range);
        g.attribute("units", std::string("velocity over thermal speed v_0 = sqrt(2T/m)"));
        auto c = g.group("component");
        hist_step_ = c.series("step", {}, true);
        hist_time_ = c.series("time", {});
        hist_tau_ = c.series("tau", {});
        hist_comp_ = c.series("value", {static_cast<std::uint64_t>(o.histogram_bins)});
        c.attribute("description",
                    std::string("pdf of c_x on [-range, range], all components pooled"));
        auto sp = g.group("speed");
        sp.attribute("description",
                     std::string("pdf of |c| on [0, range]; step/time/tau as in component"));
        hist_speed_ = sp.series("value", {static_cast<std::uint64_t>(o.histogram_bins)});
    }
    const auto step = static_cast<std::int64_t>(engine_->collisions());
    const double t = static_cast<double>(engine_->time()), ta = tau();
    hist_step_->append(&step);
    hist_time_->append(&t);
    hist_tau_->append(&ta);
    hist_comp_->append(h.component_pdf.data());
    hist_speed_->append(h.speed_pdf.data());
}

template <int D>
void ParticleRun<D>::write_fields(h5::Group& root) {
    const auto& o = config_.observables;
    const auto f = coarse_grain<D>(engine_->positions(), engine_->velocities(), config_.system.L,
                                   o.fields_grid, o.fields_kernel);
    if (!field_n_) {
        auto g = root.group("fields");
        g.attribute("dimension", static_cast<std::int64_t>(D));
        g.attribute("grid", std::vector<std::int64_t>(D, o.fields_grid));
        g.attribute("L", config_.system.L);
        g.attribute("kernel", o.fields_kernel);
        g.attribute("layout", std::string(D == 2 ? "value[frame][y][x]" : "value[frame][z][y][x]"));
        h5::Dims grid(D, static_cast<std::uint64_t>(o.fields_grid));
        field_step_ = g.series("step", {}, true);
        field_time_ = g.series("time", {});
        field_tau_ = g.series("tau", {});
        field_lnE_ = g.series("ln_energy_ratio", {});
        field_n_ = g.group("n").series("value", grid);
        h5::Dims gdims = grid;
        gdims.push_back(D);
        field_g_ = g.group("g").series("value", gdims);
        field_e_ = g.group("e").series("value", grid);
        field_T_ = g.group("T").series("value", grid);
        g.group("n").attribute("description", std::string("number density (cell average)"));
        g.group("g").attribute("description", std::string("momentum density n u"));
        g.group("e").attribute("description",
                               std::string("kinetic energy per particle, lab frame"));
        g.group("T").attribute("description",
                               std::string("temperature (2/d)(e - u^2/2); 0 in empty cells"));
    }
    const auto step = static_cast<std::int64_t>(engine_->collisions());
    const double t = static_cast<double>(engine_->time()), ta = tau();
    field_step_->append(&step);
    field_time_->append(&t);
    field_tau_->append(&ta);
    // The fields are in the engine's rescaled velocity units; ln(E/E(0)) of the frame ties
    // them to the initial energy.
    const double lnE = engine_->ln_energy_ratio();
    field_lnE_->append(&lnE);
    field_n_->append(f.n.data());
    field_g_->append(f.g.data());
    field_e_->append(f.e.data());
    field_T_->append(f.T.data());
}

template <int D>
void ParticleRun<D>::write_snapshot(h5::Group& root) {
    const auto N = static_cast<std::uint64_t>(config_.system.N);
    if (!snap_r_) {
        auto pos = root.group("particles/all/position");
        snap_step_ = pos.series("step", {}, true);
        snap_time_ = pos.series("time", {});
        snap_r_ = pos.series("value", {N, D});
        auto vel = root.group("particles/all/velocity");
        snap_vstep_ = vel.series("step", {}, true);
        snap_vtime_ = vel.series("time", {});
        snap_v_ = vel.series("value", {N, D});
        auto tau_group = root.group("observables/snapshot_tau");
        snap_tau_ = tau_group.series("value", {});
        snap_tau_step_ = tau_group.series("step", {}, true);
        snap_tau_time_ = tau_group.series("time", {});
        // The box as a time-dependent element beside the snapshots, its edge vectors as the
        // rows of a D x D matrix: both are H5MD 1.1, and MDAnalysis reads only this form.
        auto edges = root.group("particles/all/box/edges");
        snap_estep_ = edges.series("step", {}, true);
        snap_etime_ = edges.series("time", {});
        snap_edges_ = edges.series("value", {D, D});
    }
    const auto step = static_cast<std::int64_t>(engine_->collisions());
    const double t = static_cast<double>(engine_->time()), ta = tau();
    std::vector<double> buf;
    buf.reserve(N * D);
    for (const auto& r : engine_->positions()) buf.insert(buf.end(), r.begin(), r.end());
    snap_step_->append(&step);
    snap_time_->append(&t);
    snap_r_->append(buf.data());
    buf.clear();
    for (const auto& v : engine_->velocities()) buf.insert(buf.end(), v.begin(), v.end());
    snap_vstep_->append(&step);
    snap_vtime_->append(&t);
    snap_v_->append(buf.data());
    snap_tau_->append(&ta);
    snap_tau_step_->append(&step);
    snap_tau_time_->append(&t);
    std::vector<double> box(static_cast<std::size_t>(D * D), 0.0);
    for (int k = 0; k < D; ++k) box[static_cast<std::size_t>(k * (D + 1))] = config_.system.L;
    snap_estep_->append(&step);
    snap_etime_->append(&t);
    snap_edges_->append(box.data());
    snap_taus_.push_back(ta);
}

// particles.xdmf (io/xdmf.hpp): each snapshot's particles as points with their velocities;
// without snapshots, the box's edges as a fixed vector instead.
template <int D>
std::string ParticleRun<D>::describe_snapshots(h5::Group& root) {
    if (snap_taus_.empty()) {
        root.group("particles/all/box")
            .write("edges", std::vector<double>(D, config_.system.L), {D});
        return {};
    }
    io::XdmfSeries x(root, "particles.h5", D);
    x.moving_points("/particles/all/position/value", static_cast<std::uint64_t>(config_.system.N));
    const std::vector<io::XdmfAttribute> attributes{
        {"velocity", {"/particles/all/velocity/value"}, true}};
    for (std::size_t f = 0; f < snap_taus_.size(); ++f) x.frame(snap_taus_[f], f, attributes);
    return x.text();
}

template <int D>
void ParticleRun<D>::write_metadata(h5::Group& root) {
    auto h5md = root.group("h5md");
    h5md.attribute("version", std::vector<std::int64_t>{1, 1});
    root.group("h5md/author").attribute("name", std::string("granflow user"));
    auto creator = root.group("h5md/creator");
    creator.attribute("name", std::string("granflow"));
    creator.attribute("version", std::string(kVersion));

    auto box = root.group("particles/all/box");
    box.attribute("dimension", static_cast<std::int64_t>(D));
    std::vector<std::string> kinds(D, "periodic"); // H5MD: "none" across walls
    for (int k = 0; k < D; ++k)
        if (config_.walls.axes[static_cast<std::size_t>(k)])
            kinds[static_cast<std::size_t>(k)] = "none";
    box.attribute("boundary", kinds);
    // edges: beside the snapshots, or a fixed vector when there are none (describe_snapshots).

    auto par = root.group("parameters");
    par.write("scene", scene_.text());
    par.write("scene_effective", scene_.effective_text());
    par.attribute("scene_file", scene_.name());
    par.attribute("kind", std::string("particles"));
    par.attribute("dimension", static_cast<std::int64_t>(D));
    par.attribute("N", config_.system.N);
    par.attribute("L", config_.system.L);
    par.attribute("phi", config_.system.phi);
    par.attribute("alpha", config_.system.alpha);
    par.attribute("seed", static_cast<std::int64_t>(config_.system.seed));
    par.attribute("tc", config_.engine.tc);
    par.attribute("tc_relative", static_cast<std::int64_t>(config_.engine.tc_relative));
    par.attribute("equilibration", config_.equilibration);
    par.attribute("boundary", config_.walls.kind);
    if (config_.walls.any())
        par.write("wall_temperature",
                  std::vector<double>(config_.walls.temperature.begin(),
                                      config_.walls.temperature.begin() + config_.wall_count()),
                  {static_cast<std::uint64_t>(config_.wall_count())});
}

template <int D>
void ParticleRun<D>::write_series(h5::Group& root) {
    const auto& ts = series_;
    const auto frames = static_cast<std::uint64_t>(ts.step.size());
    auto put = [&](const std::string& name, const std::vector<double>& value, h5::Dims dims,
                   const std::string& description) {
        auto g = root.group("observables/" + name);
        g.write("step", ts.step, {frames});
        g.write("time", ts.time, {frames});
        g.write("value", value, dims);
        g.attribute("description", description);
    };
    put("tau", ts.tau, {frames}, "collisions per particle 2C/N");
    put("energy_ratio", ts.energy_ratio, {frames}, "E/E(0), kinetic energy");
    put("ln_energy_ratio", ts.ln_energy_ratio, {frames},
        "ln(E/E(0)), exact where E/E(0) underflows");
    put("momentum", ts.momentum, {frames, D}, "total momentum (m = 1)");
    put("a2", ts.a2, {frames}, "Sonine coefficient d<c^4>/((d+2)<c^2>^2) - 1");
    std::vector<double> tc(ts.tc_collisions.begin(), ts.tc_collisions.end());
    put("tc_collisions", tc, {frames}, "collisions made elastic by the TC model (cumulative)");
    std::vector<double> coll(ts.step.begin(), ts.step.end());
    put("collisions", coll, {frames}, "binary collisions C since t = 0");
    if (config_.walls.any()) {
        const h5::Dims walls{frames, static_cast<std::uint64_t>(config_.wall_count())};
        put("wall_energy", ts.wall_energy, walls,
            "energy each wall gave the gas, cumulative (walls 2k at 0 and 2k+1 at L on axis k)");
        put("wall_impulse", ts.wall_impulse, walls,
            "normal momentum each wall gave the gas, cumulative (same wall order)");
    }
}

template <int D>
std::string ParticleRun<D>::run() {
    const auto wall_begin = std::chrono::steady_clock::now();
    prepare_output_directory(options_.out_dir);
    PendingFile h5_pending(options_.out_dir / "particles.h5");
    auto file = h5::File::create(h5_pending.temporary().string());
    auto root = file.root();

    prepare();
    write_metadata(root);

    const auto& o = config_.observables;
    const std::int64_t N = config_.system.N;
    const std::uint64_t end = collisions_at(config_.tau_end, N);
    Schedule hist = make_schedule(o.histogram_tau, N);
    Schedule fields = make_schedule(o.fields_tau, N);
    Schedule snaps = make_schedule(o.snapshot_tau, N);
    std::uint64_t series_index = 0;
    auto next_series = [&] {
        return collisions_at(static_cast<double>(series_index) * o.series_dtau, N);
    };

    // Inelastic-collapse guard: over each tau unit real time must advance by a fair fraction of
    // a mean free time; otherwise the run is stuck in a collapse and says so.
    const double n = config_.system.n;
    std::uint64_t guard_at = static_cast<std::uint64_t>(N);
    long double guard_time = 0.0L;

    Progress progress("particles", "tau", 0.0, config_.tau_end, options_.progress);
    const auto run_begin = std::chrono::steady_clock::now();
    std::string stop_reason = "tau_end reached", failure;
    while (true) {
        const std::uint64_t c = engine_->collisions();
        if (c >= next_series()) {
            record_series();
            while (next_series() <= c) ++series_index;
        }
        if (hist.due(c)) write_histogram(root);
        if (fields.due(c)) write_fields(root);
        if (snaps.due(c)) write_snapshot(root);
        if (c >= end) break;
        const std::uint64_t chunk =
            std::max<std::uint64_t>(static_cast<std::uint64_t>(N) / 2, 20000);
        const std::uint64_t target = std::min(
            {end, next_series(), hist.pending(), fields.pending(), snaps.pending(), c + chunk});
        if (interrupted()) {
            stop_reason = "interrupted by a signal";
            record_series();
            break;
        }
        if (!engine_->run_until_collisions(target)) {
            stop_reason = "no more collisions: the particles no longer meet";
            record_series();
            break;
        }
        if (engine_->collisions() >= guard_at) {
            // In long double: after tau ~ 10^4 of a cooling gas E/E0 is below the smallest
            // double (1e-308, denormal to 5e-324), T would round to 0 and the free time to
            // infinity, and the guard would fire on a healthy gas (it did, at tau = 9880).
            const long double now = engine_->time();
            const long double T = engine_->kinetic_energy() * 2.0L / D;
            const long double free_time =
                1.0L / (physics::collision_frequency(D, n, 1.0) * std::sqrt(T));
            if (now - guard_time < 1e-6L * free_time) {
                failure =
                    "inelastic collapse at tau = " + std::to_string(tau()) +
                    ": real time stopped advancing (collisions pile up in a finite time); " +
                    (config_.engine.tc > 0 && config_.engine.tc_relative
                         ? "the TC model's duration particles.tc = " +
                               std::to_string(config_.engine.tc) +
                               " mean free times does not stop it: raise it"
                     : config_.engine.tc > 0
                         ? "the TC model's duration particles.tc = " +
                               std::to_string(config_.engine.tc) +
                               " is too short for the gas by now (it is a real time, and the "
                               "gas has cooled): raise it, or set particles.tc_relative = true "
                               "(tc in mean free times)"
                         : std::string("switch on the TC model with particles.tc > 0"));
                stop_reason = "failed";
                record_series();
                break;
            }
            guard_time = now;
            guard_at = engine_->collisions() + static_cast<std::uint64_t>(N);
        }
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - run_begin).count();
        char rate[64];
        std::snprintf(rate, sizeof rate, "%.2f M coll/s",
                      seconds > 0 ? engine_->collisions() / seconds * 1e-6 : 0.0);
        progress.update(tau(), rate);
    }
    progress.finish();
    const double run_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - run_begin).count();

    write_series(root);
    const std::string xdmf = describe_snapshots(root);
    const std::size_t overlaps = engine_->count_overlaps();
    const auto& st = engine_->statistics();
    nlohmann::json summary = {
        {"kind", "particles"},
        {"dimension", D},
        {"N", N},
        {"L", config_.system.L},
        {"phi", config_.system.phi},
        {"alpha", config_.system.alpha},
        {"seed", config_.system.seed},
        {"boundary", config_.walls.kind},
        {"tau", tau()},
        {"t", static_cast<double>(engine_->time())},
        {"collisions", st.collisions},
        {"energy_ratio", engine_->energy_ratio()},
        {"ln_energy_ratio", engine_->ln_energy_ratio()},
        {"tc_collisions", st.tc_collisions},
        {"overlaps", overlaps},
        {"contact_collisions", st.contact_collisions},
        {"cell_crossings", st.cell_crossings},
        {"wall_hits", st.wall_hits},
        {"wall_heat_per_particle", st.wall_heat / static_cast<double>(N)},
        {"stale_events", st.stale_events},
        {"rescalings", st.rescalings},
        {"cell_resizes", st.cell_resizes},
        {"cell_width", engine_->cell_width()},
        {"stop_reason", stop_reason},
        {"error", failure},
        {"run_seconds", run_seconds},
        {"wall_seconds",
         std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count()},
        {"collisions_per_second", run_seconds > 0 ? st.collisions / run_seconds : 0.0},
    };
    root.group("parameters").write("summary", summary.dump(2));
    file.close();
    h5_pending.commit();
    if (!xdmf.empty()) write_text_file(options_.out_dir / "particles.xdmf", xdmf);
    const std::string text = summary.dump(2) + "\n";
    write_text_file(options_.out_dir / "summary.json", text);
    // A failed run keeps what it wrote (series to the failure, frames, summary) and says why.
    if (!failure.empty()) throw std::runtime_error(failure);
    return text;
}

} // namespace

std::string run_particles(const Scene& scene, const ParticleConfig& config,
                          const RunOptions& options) {
    if (config.system.dimension == 2) return ParticleRun<2>(scene, config, options).run();
    return ParticleRun<3>(scene, config, options).run();
}

} // namespace granflow::particle
