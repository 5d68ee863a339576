#include "granflow/continuum/wall_run.hpp"

#include "granflow/continuum/diagnosis.hpp"
#include "run_outputs.hpp"
#include "scene_keys.hpp"

#include "granflow/interrupt.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/output.hpp"
#include "granflow/progress.hpp"
#include "granflow/random.hpp"
#include "granflow/version.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <sstream>

namespace granflow::continuum {

namespace {
constexpr double kPi = std::numbers::pi;
struct Interruption : std::exception {
    const char* what() const noexcept override { return "interrupted"; }
};
} // namespace

bool has_walls(const Scene& scene) {
    return scene.get_string("boundary.kind", "periodic") != "periodic";
}

WallContinuumConfig read_wall_continuum_config(const Scene& scene) {
    WallContinuumConfig c;
    c.system = read_system(scene, false);
    if (c.system.dimension != 2)
        scene.fail("system.dimension", "walls in the continuum are 2D only so far");
    c.tau_end = scene.get_double("run.tau_end");
    if (!(c.tau_end > 0)) scene.fail("run.tau_end", "must be positive");
    auto& h = c.hydro;
    h.model = read_gas_model(scene, c.system);
    h.phi0 = c.system.phi;
    h.L = c.system.L;
    h.walls = read_walls(scene, 2);
    // One value for both axes or [across x, along y].
    std::vector<double> g;
    try {
        g = {static_cast<double>(scene.get_int("continuum.grid", 32))};
    } catch (const InputError&) {
        g = scene.get_doubles("continuum.grid", {});
    }
    if (g.size() == 1) g.push_back(g[0]);
    if (g.size() != 2) scene.fail("continuum.grid", "one value, or [x, y]");
    for (std::size_t k = 0; k < 2; ++k) {
        if (!(g[k] >= 4 && g[k] <= 512 && g[k] == std::floor(g[k]) &&
              static_cast<int>(g[k]) % 2 == 0))
            scene.fail("continuum.grid",
                       "with walls: even numbers in [4, 512] (Chebyshev intervals across "
                       "walls, Fourier points along the channel), got " +
                           std::to_string(g[k]));
        h.grid[k] = static_cast<int>(g[k]);
    }
    set_switches(read_switches(scene), h);
    auto& in = c.integrator;
    in.method = scene.get_string("continuum.integrator", "imex4");
    try {
        (void)nominal_order(in.method);
    } catch (const std::exception& e) {
        scene.fail("continuum.integrator", e.what());
    }
    read_tolerances(scene, in);
    c.initial = scene.get_string("continuum.initial.kind", "rest");
    if (c.initial != "rest" && c.initial != "mode" && c.initial != "noise")
        scene.fail("continuum.initial.kind", "with walls: \"rest\", \"mode\" or \"noise\"");
    c.amplitude = scene.get_double("continuum.initial.amplitude", 1e-3);
    if (!(c.amplitude >= 0 && c.amplitude < 1))
        scene.fail("continuum.initial.amplitude", "must lie in [0, 1) (relative perturbation)");
    if (c.initial == "mode") {
        c.field = scene.get_string("continuum.initial.field", "uy");
        if (c.field != "n" && c.field != "T" && c.field != "ux" && c.field != "uy")
            scene.fail("continuum.initial.field", "must be one of n, T, ux, uy");
        const auto wv = scene.get_doubles("continuum.initial.wavevector", {1.0, 0.0});
        if (wv.size() != 2) scene.fail("continuum.initial.wavevector", "needs two mode numbers");
        c.wavevector.clear();
        for (double w : wv) {
            if (w != std::floor(w) || w < 0)
                scene.fail("continuum.initial.wavevector", "mode numbers are integers >= 0");
            c.wavevector.push_back(static_cast<int>(w));
        }
    }
    auto taus = scene.get_doubles("observables.fields_tau", {});
    for (double t : taus)
        if (!(t >= 0 && t <= c.tau_end))
            scene.fail("observables.fields_tau", "every tau must lie in [0, run.tau_end]");
    std::sort(taus.begin(), taus.end());
    c.fields_tau = taus;
    c.series_dtau = scene.get_double("observables.series_dtau", std::max(c.tau_end / 200.0, 1e-3));
    if (!(c.series_dtau > 0)) scene.fail("observables.series_dtau", "must be positive");
    c.max_energy_error = scene.get_double("continuum.max_energy_error", 0.1);
    if (!(c.max_energy_error > 0)) scene.fail("continuum.max_energy_error", "must be positive");
    return c;
}

namespace {

class WallRun {
  public:
    WallRun(const Scene& scene, const WallContinuumConfig& c, std::filesystem::path out,
            bool progress)
        : scene_(scene), c_(c), out_(std::move(out)), progress_(progress), h_(c.hydro) {}
    std::string run();

  private:
    const Scene& scene_;
    const WallContinuumConfig& c_;
    std::filesystem::path out_;
    bool progress_;
    WallHydrodynamics h_;
    std::vector<double> y_;
    double energy0_ = 1.0, mass0_ = 1.0;
    std::vector<double> s_tau_, s_tau_h_, s_lnE_, s_balance_, s_mass_, s_heat_, s_diss_,
        s_momentum_, s_flow_;
    std::vector<double> frame_tau_;
    std::optional<h5::Series> f_tau_, f_tau_h_, f_lnT_, f_n_, f_ux_, f_uy_, f_T_, p_n_, p_T_, p_uy_;
    std::int64_t frames_ = 0;

    void initial_state();
    double ln_t_ref(double tau_h) const { return h_.hcs_scaling() ? -h_.zeta_star() * tau_h : 0.0; }
    void record_series(double tau_h);
    void write_frame(h5::Group& root, double tau_h);
    void write_xdmf() const; // continuum.xdmf: the frames on the collocation points

    std::string extremes() const;
};

void WallRun::initial_state() {
    y_ = h_.rest_state();
    const auto& ax = h_.axis(0);
    const auto& ay = h_.axis(1);
    const auto nx = static_cast<std::size_t>(ax.n), ny = static_cast<std::size_t>(ay.n);
    // Wall-compatible basis along an axis: across walls cos (even fields) or sin (the normal
    // velocity, and a no-slip tangential one) of m pi x/L; along a periodic axis cos(2 pi m x/L).
    auto basis = [](const spectral::CollocationAxis& a, double x, int m, bool odd) {
        if (!a.walls()) return std::cos(2 * kPi * m * x / a.length);
        return odd ? std::sin(m * kPi * x / a.length) : std::cos(m * kPi * x / a.length);
    };
    const bool noslip = h_.hcs_scaling() ? false : !c_.hydro.walls.slip;
    auto odd_along = [&](std::size_t f, int axis) {
        if (f == 1) return axis == 0 || (axis == 1 && noslip); // ux: normal to x walls
        if (f == 2) return axis == 1 || (axis == 0 && noslip);
        return false;
    };
    auto add_mode = [&](std::size_t f, int mx, int my, double A, double phase_y) {
        double* v = h_.field(y_.data(), f);
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < nx; ++i) {
                const double bx = basis(ax, ax.x[i], mx, odd_along(f, 0));
                const double by = ay.walls()
                                      ? basis(ay, ay.x[j], my, odd_along(f, 1))
                                      : std::cos(2 * kPi * my * ay.x[j] / ay.length + phase_y);
                v[i + nx * j] += A * bx * by;
            }
    };
    if (c_.initial == "mode") {
        const std::size_t f = c_.field == "n" ? 0 : c_.field == "ux" ? 1 : c_.field == "uy" ? 2 : 3;
        add_mode(f, c_.wavevector[0], c_.wavevector[1], c_.amplitude, 0.0);
    } else if (c_.initial == "noise") {
        // Random amplitudes of the low modes (mode numbers 1..6 across, 0..6 along) of every
        // field, with a random phase along a periodic axis; each field's rms is `amplitude`.
        Random rng(c_.system.seed * 0x9E3779B97F4A7C15ull + 29);
        for (std::size_t f = 0; f < 4; ++f)
            for (int mx = 0; mx <= 6; ++mx)
                for (int my = 0; my <= 6; ++my) {
                    if (mx == 0 && my == 0) continue;
                    add_mode(f, mx, my, c_.amplitude * rng.normal() / 7.0, 2 * kPi * rng.uniform());
                }
    }
    h_.impose_walls(y_.data());
}

void WallRun::record_series(double tau_h) {
    double thermal, flow;
    h_.energy(y_.data(), thermal, flow);
    const double lnT = ln_t_ref(tau_h);
    const double E = thermal + flow, W = h_.dissipated(y_.data()), Q = h_.wall_heat(y_.data());
    s_tau_.push_back(h_.collision_clock(y_.data()));
    s_tau_h_.push_back(tau_h);
    s_lnE_.push_back(std::log(E / energy0_) + lnT);
    // physics.md section 8 with the walls' heat: (E + W - Q) T_ref = E(0).
    s_balance_.push_back(((E + W - Q) * std::exp(lnT) - energy0_) / energy0_);
    s_mass_.push_back(h_.mass(y_.data()));
    s_heat_.push_back(Q * std::exp(lnT));
    s_diss_.push_back(W * std::exp(lnT));
    s_flow_.push_back(flow / E);
    const auto p = h_.momentum(y_.data());
    for (double m : p) s_momentum_.push_back(m * std::sqrt(2.0) * std::exp(0.5 * lnT));
}

void WallRun::write_frame(h5::Group& root, double tau_h) {
    const auto nx = static_cast<std::uint64_t>(h_.axis(0).n),
               ny = static_cast<std::uint64_t>(h_.axis(1).n);
    const h5::Dims dims{ny, nx};
    if (!f_n_) {
        auto fl = root.group("fields");
        fl.attribute("dimension", std::int64_t{2});
        fl.attribute("boundary", c_.hydro.walls.kind);
        fl.attribute("L", c_.system.L);
        fl.attribute("layout", std::string("value[frame][y][x] at the collocation points "
                                           "grid/x, grid/y"));
        f_tau_ = fl.series("tau", {});
        f_tau_h_ = fl.series("tau_H", {});
        f_lnT_ = fl.series("ln_T_ref", {});
        f_n_ = fl.group("n").series("value", dims);
        f_T_ = fl.group("T").series("value", dims);
        f_ux_ = fl.group("ux").series("value", dims);
        f_uy_ = fl.group("uy").series("value", dims);
        fl.group("n").attribute("description", std::string("number density n (sigma^-2)"));
        fl.group("T").attribute("description",
                                std::string("T/T0 (fixed reference) or T/T_H: real T/T0 = T "
                                            "exp(ln_T_ref)"));
        fl.group("ux").attribute(
            "description", std::string("u/v_ref, v_ref = sqrt(2 T_ref), T_ref = exp(ln_T_ref)"));
        if (h_.axis(0).walls() && !h_.axis(1).walls()) {
            auto pr = root.group("profiles");
            pr.attribute("description",
                         std::string("channel profiles averaged along y, at grid/x"));
            p_n_ = pr.group("n").series("value", {nx});
            p_T_ = pr.group("T").series("value", {nx});
            p_uy_ = pr.group("uy").series("value", {nx});
        }
    }
    const std::size_t np = h_.points();
    std::vector<double> out(np);
    const double* a = h_.field(y_.data(), 0);
    const double* b = h_.field(y_.data(), 3);
    for (std::size_t p = 0; p < np; ++p) out[p] = c_.system.n * std::exp(a[p]);
    f_n_->append(out.data());
    std::vector<double> T(np);
    for (std::size_t p = 0; p < np; ++p) T[p] = std::exp(b[p]);
    f_T_->append(T.data());
    f_ux_->append(h_.field(y_.data(), 1));
    f_uy_->append(h_.field(y_.data(), 2));
    if (p_n_) {
        const auto NX = static_cast<std::size_t>(nx), NY = static_cast<std::size_t>(ny);
        std::vector<double> pn(NX, 0.0), pT(NX, 0.0), pu(NX, 0.0);
        for (std::size_t j = 0; j < NY; ++j)
            for (std::size_t i = 0; i < NX; ++i) {
                pn[i] += out[i + NX * j] / static_cast<double>(NY);
                pT[i] += T[i + NX * j] / static_cast<double>(NY);
                pu[i] += h_.field(y_.data(), 2)[i + NX * j] / static_cast<double>(NY);
            }
        p_n_->append(pn.data());
        p_T_->append(pT.data());
        p_uy_->append(pu.data());
    }
    const double tau = h_.collision_clock(y_.data()), lnT = ln_t_ref(tau_h);
    f_tau_->append(&tau);
    f_tau_h_->append(&tau_h);
    f_lnT_->append(&lnT);
    frame_tau_.push_back(tau);
    ++frames_;
}

// A 2DRectMesh with the collocation points as its coordinates (VXVY), so ParaView and VisIt
// show the fields where they were computed; one HyperSlab of each field per frame.
void WallRun::write_xdmf() const {
    if (frames_ == 0) return;
    const int nx = h_.axis(0).n, ny = h_.axis(1).n;
    std::ostringstream x;
    x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"2.0\">\n<Domain>\n"
      << "<Grid Name=\"continuum\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (std::int64_t f = 0; f < frames_; ++f) {
        x << "<Grid Name=\"frame" << f << "\" GridType=\"Uniform\">\n<Time Value=\""
          << frame_tau_[static_cast<std::size_t>(f)] << "\"/>\n"
          << "<Topology TopologyType=\"2DRectMesh\" Dimensions=\"" << ny << " " << nx << "\"/>\n"
          << "<Geometry GeometryType=\"VXVY\">\n<DataItem Dimensions=\"" << nx
          << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">continuum.h5:/grid/x"
          << "</DataItem>\n<DataItem Dimensions=\"" << ny
          << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">continuum.h5:/grid/y"
          << "</DataItem>\n</Geometry>\n";
        for (const char* name : {"n", "T", "ux", "uy"})
            x << "<Attribute Name=\"" << name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
              << xdmf_frame(std::string("/fields/") + name + "/value", f, frames_, ny, nx)
              << "</Attribute>\n";
        x << "</Grid>\n";
    }
    x << "</Grid>\n</Domain>\n</Xdmf>\n";
    write_text_file(out_ / "continuum.xdmf", x.str());
}

std::string WallRun::extremes() const {
    const auto nx = static_cast<std::size_t>(h_.axis(0).n);
    auto where = [&](std::size_t p) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "(x, y) = (%.4g, %.4g)",
                      h_.axis(0).x[p % nx] * h_.length_unit(),
                      h_.axis(1).x[p / nx] * h_.length_unit());
        return std::string(buf);
    };
    return last_good_state(c_.hydro.model, 2, c_.system.phi, h_.points(), h_.field(y_.data(), 0),
                           h_.field(y_.data(), 3), {h_.field(y_.data(), 1), h_.field(y_.data(), 2)},
                           "T_ref", where);
}

std::string WallRun::run() {
    const auto wall_begin = std::chrono::steady_clock::now();
    prepare_output_directory(out_);
    PendingFile pending(out_ / "continuum.h5");
    auto file = h5::File::create(pending.temporary().string());
    auto root = file.root();
    auto par = root.group("parameters");
    par.write("scene", scene_.text());
    par.write("scene_effective", scene_.effective_text());
    par.attribute("kind", std::string("continuum"));
    par.attribute("boundary", c_.hydro.walls.kind);
    par.attribute("scaling", std::string(h_.hcs_scaling() ? "hcs" : "fixed"));
    par.attribute("version", std::string(kVersion));
    par.attribute("l0", h_.length_unit());
    {
        auto g = root.group("grid");
        for (int k = 0; k < 2; ++k) {
            const auto& ax = h_.axis(k);
            std::vector<double> x(ax.x), w(ax.weight);
            for (double& v : x) v *= h_.length_unit(); // sigma
            for (double& v : w) v *= h_.length_unit();
            const std::string name = k == 0 ? "x" : "y";
            g.write(name, x, {static_cast<std::uint64_t>(x.size())});
            g.write(name + "_weight", w, {static_cast<std::uint64_t>(w.size())});
            g.attribute(name + "_kind", ax.name());
        }
    }
    initial_state();
    double thermal0, flow0;
    h_.energy(y_.data(), thermal0, flow0);
    energy0_ = thermal0 + flow0;
    mass0_ = h_.mass(y_.data());

    const bool imex = is_imex(c_.integrator.method);
    h_.set_implicit_coefficients(y_.data());
    TimeIntegrator integ(
        h_.size(), c_.integrator,
        [&](double, const double* s, double* f) { imex ? h_.explicit_rhs(s, f) : h_.rhs(s, f); },
        imex ? TimeIntegrator::Rhs(
                   [&](double, const double* s, double* f) { h_.implicit_rhs(s, f); })
             : TimeIntegrator::Rhs{},
        imex ? TimeIntegrator::LinearSolve(
                   [&](double g, const double* b, double* x) { h_.solve_implicit(g, b, x); })
             : TimeIntegrator::LinearSolve{});
    integ.set_post_step([&](double, double* s) {
        h_.project(s, mass0_);
        if (interrupted()) throw Interruption{};
    });
    integ.reset(0.0, y_.data());
    const std::size_t clock = 4 * h_.points();
    double tau_h = 0.0;
    std::size_t next_field = 0, series_index = 0;
    std::string status = "tau_end reached", failure;
    Progress bar("continuum (walls)", "tau", 0.0, c_.tau_end, progress_);
    const auto run_begin = std::chrono::steady_clock::now();
    while (true) {
        const double tau = h_.collision_clock(y_.data());
        if (tau >= series_index * c_.series_dtau - 1e-9) {
            record_series(tau_h);
            while (series_index * c_.series_dtau <= tau + 1e-9) ++series_index;
            if (std::abs(s_balance_.back()) > c_.max_energy_error) {
                status = "failed";
                failure = energy_balance_message(tau, s_balance_.back(), c_.max_energy_error);
                break;
            }
        }
        while (next_field < c_.fields_tau.size() && c_.fields_tau[next_field] <= tau + 1e-9) {
            write_frame(root, tau_h);
            ++next_field;
        }
        // The implicit diffusion follows the state: its coefficients are renewed at every
        // series point (the integrator restarts there with the step it would take next).
        if (imex && integ.steps() > 0) {
            h_.set_implicit_coefficients(y_.data());
            integ.reset(tau_h, y_.data(), integ.next_step());
        }
        if (tau >= c_.tau_end - 1e-9) break;
        if (interrupted()) {
            status = "interrupted by a signal";
            break;
        }
        double target = std::min(c_.tau_end, series_index * c_.series_dtau);
        if (next_field < c_.fields_tau.size()) target = std::min(target, c_.fields_tau[next_field]);
        try {
            tau_h =
                integ.advance_until(clock, target, tau_h + 10.0 * (target - tau) + 10.0, y_.data());
            h_.project(y_.data(), mass0_);
        } catch (const Interruption&) {
            status = "interrupted by a signal";
            break;
        } catch (const std::exception& e) {
            status = "failed";
            failure = std::string("continuum: stopped at tau = ") + std::to_string(tau) + ": " +
                      e.what() + "; last good state: " + extremes();
            break;
        }
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - run_begin).count();
        char rate[64];
        std::snprintf(rate, sizeof rate, "%.1f steps/s",
                      seconds > 0 ? static_cast<double>(integ.steps()) / seconds : 0.0);
        bar.update(h_.collision_clock(y_.data()), rate);
    }
    bar.finish();
    const auto frames = static_cast<std::uint64_t>(s_tau_.size());
    auto put = [&](const std::string& name, const std::vector<double>& v, h5::Dims dims,
                   const std::string& what) {
        auto g = root.group("observables/" + name);
        g.write("value", v, dims);
        g.write("tau", s_tau_, {frames});
        g.attribute("description", what);
    };
    put("tau_H", s_tau_h_, {frames}, "omega0 t (fixed reference) or the HCS clock");
    put("ln_energy_ratio", s_lnE_, {frames}, "ln(E/E(0)), E the energy per particle");
    put("energy_balance", s_balance_, {frames}, "(E + W - Q)/E(0) - 1 (physics.md section 8)");
    put("mass", s_mass_, {frames}, "<n>/n0");
    put("wall_heat", s_heat_, {frames}, "heat the walls gave, per particle, units of T0");
    put("dissipated", s_diss_, {frames}, "energy lost in collisions, per particle, units of T0");
    put("flow_fraction", s_flow_, {frames}, "flow share of the energy");
    put("momentum", s_momentum_, {frames, 2}, "momentum per particle, units of sqrt(m T0)");
    double mass_drift = 0.0, residual = 0.0;
    for (double m : s_mass_) mass_drift = std::max(mass_drift, std::abs(m / mass0_ - 1.0));
    for (double b : s_balance_) residual = std::max(residual, std::abs(b));
    nlohmann::json summary = {
        {"kind", "continuum"},
        {"boundary", c_.hydro.walls.kind},
        {"scaling", h_.hcs_scaling() ? "hcs" : "fixed"},
        {"status", status},
        {"tau", h_.collision_clock(y_.data())},
        {"tau_H", tau_h},
        {"ln_energy_ratio", s_lnE_.empty() ? 0.0 : s_lnE_.back()},
        {"wall_heat_per_particle", s_heat_.empty() ? 0.0 : s_heat_.back()},
        {"steps", integ.steps()},
        {"rhs_evaluations", integ.rhs_evaluations()},
        {"wall_seconds",
         std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count()},
        {"mass_drift", mass_drift},
        {"energy_balance_residual", residual},
        {"frames", frames_},
        {"grid", std::vector<int>(c_.hydro.grid.begin(), c_.hydro.grid.end())},
        {"integrator", c_.integrator.method},
    };
    if (!failure.empty()) summary["error"] = failure;
    const std::string text =
        finish_outputs(file, par, pending, summary, out_, [this] { write_xdmf(); });
    if (!failure.empty()) throw std::runtime_error(failure);
    return text;
}

} // namespace

std::string run_wall_continuum(const Scene& scene, const WallContinuumConfig& config,
                               const std::filesystem::path& out_dir, bool progress) {
    return WallRun(scene, config, out_dir, progress).run();
}

} // namespace granflow::continuum
