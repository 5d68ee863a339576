#include "granflow/continuum/continuum_run.hpp"
#include "granflow/continuum/diagnosis.hpp"
#include "granflow/continuum/stochastic_integrator.hpp"
#include "run_outputs.hpp"
#include "scene_keys.hpp"

#include "granflow/analysis/structure_factors.hpp"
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
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>

namespace granflow::continuum {

namespace {
// Thrown from the integrator's post-step hook when SIGINT/SIGTERM arrived.
struct Interruption : std::exception {
    const char* what() const noexcept override { return "interrupted"; }
};
} // namespace

ContinuumConfig read_continuum_config(const Scene& scene) {
    ContinuumConfig c;
    c.system = read_system(scene, false);
    c.tau_end = scene.get_double("run.tau_end");
    if (!(c.tau_end > 0)) scene.fail("run.tau_end", "must be positive");
    auto& h = c.hydro;
    // alpha = 1 is allowed: the HCS units are then fixed (T_H = T(0)), the elastic limit.
    h.model = read_gas_model(scene, c.system);
    h.phi0 = c.system.phi;
    h.L = c.system.L;
    h.grid = static_cast<int>(scene.get_int("continuum.grid", 64));
    if (h.grid < 8 || h.grid % 4 || h.grid > 8192)
        scene.fail("continuum.grid", "must be a multiple of 4 in [8, 8192]");
    set_switches(read_switches(scene), h);
    const std::string eqs = scene.get_string("continuum.equations", "nonlinear");
    if (eqs != "nonlinear" && eqs != "linearised")
        scene.fail("continuum.equations", "must be \"nonlinear\" or \"linearised\"");
    h.linearised = eqs == "linearised";
    if (h.linearised && h.tc > 0)
        scene.fail("continuum.tc", "the TC model is for the nonlinear equations");
    h.threads = static_cast<int>(scene.get_int("continuum.threads", 1));
    if (h.threads < 1) scene.fail("continuum.threads", "must be >= 1");
    auto& in = c.integrator;
    h.fluctuating = scene.get_bool("continuum.fluctuating", false);
    in.method = scene.get_string("continuum.integrator", h.fluctuating ? "srk3" : "imex4");
    if (h.fluctuating) {
        if (in.method != "srk3")
            scene.fail("continuum.integrator",
                       "fluctuating hydrodynamics is integrated by \"srk3\" (fixed steps)");
        if (h.linearised) scene.fail("continuum.fluctuating", "is for the nonlinear equations");
    } else if (in.method == "srk3") {
        scene.fail("continuum.integrator", "\"srk3\" is for continuum.fluctuating = true");
    } else {
        try {
            (void)nominal_order(in.method);
        } catch (const std::invalid_argument& e) {
            scene.fail("continuum.integrator", e.what());
        }
    }
    read_tolerances(scene, in);
    in.fixed_step = scene.get_double("continuum.fixed_step", 0.0);
    if (!(in.fixed_step >= 0)) scene.fail("continuum.fixed_step", "must be >= 0 (0: adaptive)");
    if (h.fluctuating && !(in.fixed_step > 0))
        scene.fail("continuum.fixed_step", "fluctuating runs need a fixed step (tau_H units)");
    auto& ic = c.initial;
    ic.kind = scene.get_string("continuum.initial.kind", "noise");
    if (ic.kind != "noise" && ic.kind != "mode" && ic.kind != "hcs" && ic.kind != "file" &&
        ic.kind != "restart")
        scene.fail("continuum.initial.kind",
                   "must be \"noise\", \"mode\", \"hcs\", \"file\" or \"restart\"");
    if (ic.kind == "file" || ic.kind == "restart") {
        ic.path = scene.get_string("continuum.initial.path");
        ic.frame = scene.get_int("continuum.initial.frame", -1);
    }
    ic.amplitude = scene.get_double("continuum.initial.amplitude", ic.kind == "mode" ? 1e-3 : 1.0);
    if (!(ic.amplitude >= 0)) scene.fail("continuum.initial.amplitude", "must be >= 0");
    ic.smoothing = scene.get_double("continuum.initial.smoothing", 0.0);
    if (!(ic.smoothing >= 0))
        scene.fail("continuum.initial.smoothing", "must be >= 0 (a length in sigma)");
    ic.field = scene.get_string("continuum.initial.field", "uy");
    if (ic.field != "n" && ic.field != "T" && ic.field != "ux" && ic.field != "uy" &&
        ic.field != "uz")
        scene.fail("continuum.initial.field", "must be one of n, T, ux, uy, uz");
    if (ic.field == "uz" && c.system.dimension == 2)
        scene.fail("continuum.initial.field", "uz needs dimension = 3");
    const auto wv = scene.get_doubles("continuum.initial.wavevector", {1.0, 0.0});
    ic.wavevector.assign(wv.begin(), wv.end());
    if (wv.size() != static_cast<std::size_t>(c.system.dimension))
        scene.fail("continuum.initial.wavevector", "needs one integer per dimension");
    auto taus = scene.get_doubles("observables.fields_tau", {});
    for (double t : taus)
        if (!(t >= 0 && t <= c.tau_end))
            scene.fail("observables.fields_tau", "every tau must lie in [0, run.tau_end]");
    std::sort(taus.begin(), taus.end());
    c.fields_tau = taus;
    c.series_dtau = scene.get_double("observables.series_dtau", std::max(c.tau_end / 200.0, 1e-3));
    c.max_energy_error = scene.get_double("continuum.max_energy_error", 0.1);
    if (!(c.max_energy_error > 0))
        scene.fail("continuum.max_energy_error", "must be positive (a relative energy error)");
    if (!(c.series_dtau > 0)) scene.fail("observables.series_dtau", "must be positive");
    return c;
}

namespace {

class ContinuumRun {
  public:
    ContinuumRun(const Scene& scene, const ContinuumConfig& c, std::filesystem::path out,
                 bool progress)
        : scene_(scene), c_(c), out_(std::move(out)), progress_(progress), hydro_(c.hydro),
          state_(hydro_.size(), 0.0) {}

    std::string run();

  private:
    void initial_state();
    // Real time at HCS clock tau_H: dt = dtau_H/omega_H, omega_H = omega0 exp(-gamma0 tau_H),
    // in units sigma/sqrt(T0/m) of the initial temperature: from a particle frame the clock
    // starts at that frame's t and omega0 is taken at its real temperature.
    double real_time(double tau_h) const {
        const double g0 = 0.5 * hydro_.zeta_star();
        const double omega0 = c_.hydro.model.collision_frequency(c_.system.n, 1.0);
        const double t = g0 > 0 ? std::expm1(g0 * tau_h) / (g0 * omega0) : tau_h / omega0;
        return time_offset_ + time_scale_ * t;
    }
    double time_offset_ = 0.0, time_scale_ = 1.0;
    // Projects y onto the initial mass and momentum; the scaled momentum grows as
    // exp(zeta*/2 tau_H) because v_H decays while the physical momentum is constant.
    void conserve(double* y, double tau_h, double mass, std::vector<double> momentum) const {
        for (double& p : momentum) p *= std::exp(0.5 * hydro_.zeta_star() * tau_h);
        hydro_.project(y, mass, momentum);
    }
    void load_fields(std::vector<spectral::RealField>& f);
    void load_restart();
    nlohmann::json dynamics() const;
    double start_tau_ = 0.0;
    // Where the integration starts: tau_H, first step, counts so far (non-zero on a restart).
    double start_tau_h_ = 0.0, start_h_ = 0.0;
    long start_steps_ = 0, start_rhs_ = 0;
    // The invariants every step is projected onto: <rho> and the scaled momentum at tau_H = 0.
    double mass_target_ = 1.0;
    std::vector<double> momentum_target_;
    double start_mass_ = 1.0; // <n>/n0 of the file's frame
    // ln(E/E(0)) relative to the particle run's initial energy when starting from its fields:
    // the frame's ln E/E(0), its temperature T_p and energy per particle e_p (its units).
    double file_lnE_ = 0.0, file_Tp_ = 1.0, file_e_ = 1.0;
    double ln_energy_offset_ = 0.0;      // added to ln(E/E_start) everywhere
    std::vector<double> start_momentum_; // its <n u>/(n0 v_H)
    void record_series(double tau_h);
    void write_frame(h5::Group& root, double tau_h, double h_next, long steps, long rhs);
    void write_xdmf() const;
    std::string extremes() const;
    void mean_fields(double& mass, std::vector<double>& momentum, double& thermal,
                     double& flow) const;

    const Scene& scene_;
    const ContinuumConfig& c_;
    std::filesystem::path out_;
    bool progress_;
    Hydrodynamics hydro_;
    std::vector<double> state_;
    double energy0_ = 1.0, mass0_ = 1.0;
    // Series.
    std::vector<double> s_balance_;
    std::vector<double> s_tau_, s_tau_h_, s_t_, s_lnE_, s_thermal_, s_flow_, s_mass_, s_momentum_;
    std::optional<h5::Series> f_tau_, f_tau_h_, f_time_, f_lnTH_, f_lnE_, f_n_, f_theta_, f_vort_;
    std::optional<h5::Series> sp_tau_, sp_nn_, sp_par_, sp_perp_, sp_ee_;
    void write_spectra(h5::Group& root, const std::vector<spectral::RealField>& f, double tau);
    std::vector<h5::Series> f_u_;
    std::size_t frames_ = 0;
    std::vector<double> frame_tau_;
};

// Initial fields from a particle run's coarse-grained fields (particles.h5: n, g, T on an
// M^d grid with M = continuum.grid and the same L). The HCS reference starts at the frame's
// mass-weighted temperature T_p: theta = T/T_p, u~ = (g/n)/sqrt(2 T_p); empty cells get
// n = 1e-3 n0 and T = T_p (their number is reported). The collision clock continues from the
// frame's tau.
void ContinuumRun::load_fields(std::vector<spectral::RealField>& f) {
    const auto& ic = c_.initial;
    const int d = hydro_.dimension();
    const std::size_t np = hydro_.grid().real_size();
    try {
        auto file = h5::File::open(ic.path);
        auto fl = file.root().group("fields");
        h5::Dims dims;
        const auto n = fl.group("n").read_doubles("value", &dims);
        if (dims.size() != static_cast<std::size_t>(d + 1))
            scene_.fail("continuum.initial.path",
                        "fields of dimension " + std::to_string(dims.size() - 1));
        for (std::size_t k = 1; k < dims.size(); ++k)
            if (dims[k] != static_cast<std::uint64_t>(c_.hydro.grid))
                scene_.fail("continuum.grid",
                            "does not match the file's grid " + std::to_string(dims[k]));
        const double Lf = fl.attribute_double("L");
        if (std::abs(Lf / c_.system.L - 1.0) > 1e-9)
            scene_.fail("system.L", "does not match the file's box side " + std::to_string(Lf));
        const auto frames = static_cast<std::int64_t>(dims[0]);
        const std::int64_t fr = ic.frame < 0 ? frames - 1 : ic.frame;
        if (fr < 0 || fr >= frames)
            scene_.fail("continuum.initial.frame",
                        "the file has " + std::to_string(frames) + " frames");
        const auto g = fl.group("g").read_doubles("value");
        const auto T = fl.group("T").read_doubles("value");
        const auto taus = fl.read_doubles("tau");
        start_tau_ = taus[static_cast<std::size_t>(fr)];
        file_lnE_ = fl.read_doubles("ln_energy_ratio")[static_cast<std::size_t>(fr)];
        time_offset_ = fl.read_doubles("time")[static_cast<std::size_t>(fr)];
        const auto e = fl.group("e").read_doubles("value");
        const std::size_t off = static_cast<std::size_t>(fr) * np;
        double mass = 0.0, energy = 0.0;
        for (std::size_t p = 0; p < np; ++p) {
            mass += n[off + p];
            energy += n[off + p] * T[off + p];
        }
        if (!(mass > 0))
            scene_.fail("continuum.initial.path",
                        "frame " + std::to_string(fr) + " holds no particles");
        const double Tp = energy / mass, n_mean = mass / np, vH = std::sqrt(2.0 * Tp);
        double kinetic = 0.0;
        for (std::size_t p = 0; p < np; ++p) kinetic += n[off + p] * e[off + p];
        file_Tp_ = Tp;
        file_e_ = kinetic / mass;
        // The particles' velocities are rescaled; their real T_p = T_p e_real/e with the real
        // energy per particle e_real = (d/2) T0 E/E(0), T0 = 1.
        time_scale_ = 1.0 / std::sqrt(Tp * 0.5 * d * std::exp(file_lnE_) / file_e_);
        start_mass_ = n_mean / c_.system.n;
        start_momentum_.assign(static_cast<std::size_t>(d), 0.0);
        for (std::size_t p = 0; p < np; ++p)
            for (int i = 0; i < d; ++i)
                start_momentum_[static_cast<std::size_t>(i)] +=
                    g[(off + p) * static_cast<std::size_t>(d) + static_cast<std::size_t>(i)] /
                    (static_cast<double>(np) * c_.system.n * vH);
        std::size_t empty = 0;
        for (std::size_t p = 0; p < np; ++p) {
            const double np_ = n[off + p];
            const bool hollow = !(np_ > 1e-3 * n_mean);
            empty += hollow;
            f[0][p] = std::log((hollow ? 1e-3 * n_mean : np_) / c_.system.n);
            for (int i = 0; i < d; ++i)
                f[static_cast<std::size_t>(1 + i)][p] =
                    hollow
                        ? 0.0
                        : g[(off + p) * static_cast<std::size_t>(d) + static_cast<std::size_t>(i)] /
                              np_ / vH;
            f[static_cast<std::size_t>(d + 1)][p] =
                std::log(hollow || !(T[off + p] > 0) ? 1.0 : T[off + p] / Tp);
        }
        if (empty > 0)
            std::fprintf(
                stderr, "granflow: %zu of %zu cells of %s frame %lld were empty (set to 1e-3 n0)\n",
                empty, np, ic.path.c_str(), static_cast<long long>(fr));
    } catch (const h5::Error& e) {
        scene_.fail("continuum.initial.path", e.what());
    }
}

void ContinuumRun::initial_state() {
    const auto& g = hydro_.grid();
    const int d = hydro_.dimension();
    const std::size_t np = g.real_size();
    std::vector<spectral::RealField> f(hydro_.field_count(), g.real_field());
    const auto& ic = c_.initial;
    if (ic.kind == "noise") {
        // Equilibrium statistics of cell averages over V_c = (L/N)^d (physics.md section 3):
        // var(dn)/n^2 = S(0)/(n V_c), S(0) = 1/C_n (elastic), var(u~) = 1/(2 n V_c),
        // var(dT)/T^2 = 2/(d n V_c). Density and temperature are drawn log-normal with those
        // means and variances, so they stay positive however coarse the grid.
        const double vc = std::pow(c_.system.L / g.points_per_side(), d);
        const double n_vc = c_.system.n * vc;
        physics::GasModel elastic = c_.hydro.model;
        elastic.alpha = 1.0;
        const double var_rho =
            ic.amplitude * ic.amplitude / (elastic.compressibility(c_.system.phi) * n_vc);
        const double var_u = ic.amplitude * ic.amplitude / (2.0 * n_vc);
        const double var_T = ic.amplitude * ic.amplitude * 2.0 / (d * n_vc);
        // Velocity and temperature variances are those of the cell's own particle number
        // n0 rho V_c, so that the momentum density has variance n T/V_c exactly (S_par =
        // S_perp = 1) rather than picking up the density fluctuations as well.
        Random rng(c_.system.seed);
        const double s_rho = std::sqrt(std::log1p(var_rho));
        for (std::size_t p = 0; p < np; ++p) {
            f[0][p] = -0.5 * s_rho * s_rho + s_rho * rng.normal();
            const double rho = std::exp(f[0][p]);
            for (int i = 0; i < d; ++i)
                f[static_cast<std::size_t>(1 + i)][p] = std::sqrt(var_u / rho) * rng.normal();
            const double s_T = std::sqrt(std::log1p(var_T / rho));
            f[static_cast<std::size_t>(d + 1)][p] = -0.5 * s_T * s_T + s_T * rng.normal();
        }
        // Exact mass N and zero momentum.
        double mass = 0.0;
        std::vector<double> mom(static_cast<std::size_t>(d), 0.0);
        for (std::size_t p = 0; p < np; ++p) {
            const double rho = std::exp(f[0][p]);
            mass += rho;
            for (int i = 0; i < d; ++i)
                mom[static_cast<std::size_t>(i)] += rho * f[static_cast<std::size_t>(1 + i)][p];
        }
        for (std::size_t p = 0; p < np; ++p) {
            for (int i = 0; i < d; ++i)
                f[static_cast<std::size_t>(1 + i)][p] -= mom[static_cast<std::size_t>(i)] / mass;
            f[0][p] -= std::log(mass / static_cast<double>(np));
        }
    } else if (ic.kind == "file") {
        load_fields(f);
    } else if (ic.kind == "mode") {
        const int n = g.points_per_side();
        const int nz = d == 3 ? n : 1;
        const std::size_t target = ic.field == "n" ? 0
                                   : ic.field == "T"
                                       ? static_cast<std::size_t>(d + 1)
                                       : static_cast<std::size_t>(1 + (ic.field[1] - 'x'));
        for (int z = 0; z < nz; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    const int idx[3] = {x, y, z};
                    double phase = 0.0;
                    for (int a = 0; a < d; ++a)
                        phase += 2.0 * std::numbers::pi *
                                 ic.wavevector[static_cast<std::size_t>(a)] * idx[a] / n;
                    const double v = ic.amplitude * std::cos(phase);
                    const std::size_t p = (static_cast<std::size_t>(z) * n + y) * n + x;
                    f[target][p] = (target == 0 || target == static_cast<std::size_t>(d + 1))
                                       ? std::log1p(v)
                                       : v;
                }
    }
    for (std::size_t k = 0; k < f.size(); ++k) hydro_.from_real(f[k], k, state_.data());
    hydro_.collision_clock(state_.data()) = start_tau_;
    hydro_.dissipated(state_.data()) = 0.0;
    if ((ic.kind == "noise" || ic.kind == "file") && ic.smoothing > 0) {
        // Gaussian smoothing exp(-k^2 s^2/2) (s in units of l0 on the grid): the statistics of
        // averages over a larger volume, with no grid-scale noise left for the filter.
        const double s = ic.smoothing / hydro_.length_unit();
        for (std::size_t k = 0; k < f.size(); ++k) {
            auto* c = hydro_.field(state_.data(), k);
            for (std::size_t m = 0; m < g.spectral_size(); ++m)
                c[m] *= std::exp(-0.5 * g.k_squared(m) * s * s);
        }
    }
    // Restore mass and momentum exactly: the file's (cell averages conserve both; the log, the
    // floor of empty cells, the smoothing and the dropped Nyquist modes do not), otherwise
    // <n> = n0 and zero momentum.
    hydro_.project(state_.data(), ic.kind == "file" ? start_mass_ : 1.0,
                   ic.kind == "file" ? start_momentum_
                                     : std::vector<double>(static_cast<std::size_t>(d), 0.0));
    if (ic.kind == "file") {
        // And the particles' energy: the smoothing removes the kinetic energy of grid-scale
        // velocity noise (about 1/(n V_c) of the thermal energy) and lowers the mean of
        // exp(b); both go back as heat, a uniform factor on theta (the k = 0 mode of b).
        double mass, thermal, flow;
        std::vector<double> mom;
        mean_fields(mass, mom, thermal, flow);
        const double target = mass * file_e_ / file_Tp_;
        if (!(target > flow && thermal > 0))
            scene_.fail("continuum.initial.path", "frame energy below its flow energy");
        hydro_.field(state_.data(), static_cast<std::size_t>(d + 1))[0] +=
            static_cast<double>(np) * std::log((target - flow) / thermal);
    }
}

void ContinuumRun::mean_fields(double& mass, std::vector<double>& momentum, double& thermal,
                               double& flow) const {
    const int d = hydro_.dimension();
    std::vector<spectral::RealField> f(hydro_.field_count());
    for (std::size_t k = 0; k < f.size(); ++k) hydro_.to_real(state_.data(), k, f[k]);
    const std::size_t np = f[0].size();
    mass = thermal = flow = 0.0;
    momentum.assign(static_cast<std::size_t>(d), 0.0);
    for (std::size_t p = 0; p < np; ++p) {
        const double rho = std::exp(f[0][p]),
                     theta = std::exp(f[static_cast<std::size_t>(d + 1)][p]);
        mass += rho / np;
        thermal += 0.5 * d * rho * theta / np;
        for (int i = 0; i < d; ++i) {
            const double u = f[static_cast<std::size_t>(1 + i)][p];
            momentum[static_cast<std::size_t>(i)] += rho * u / np;
            flow += rho * u * u / np; // (1/2) rho u^2 v_H^2 = rho u~^2 T_H
        }
    }
}

void ContinuumRun::record_series(double tau_h) {
    double mass, thermal, flow;
    std::vector<double> mom;
    mean_fields(mass, mom, thermal, flow);
    const double lnTH = -hydro_.zeta_star() * tau_h;
    s_tau_.push_back(hydro_.collision_clock(state_.data()));
    s_tau_h_.push_back(tau_h);
    s_t_.push_back(real_time(tau_h));
    s_lnE_.push_back(std::log((thermal + flow) / energy0_) + lnTH + ln_energy_offset_);
    // Energy balance: (E + W) T_H = E(0), relative residual.
    s_balance_.push_back(
        ((thermal + flow + hydro_.dissipated(state_.data())) * std::exp(lnTH) - energy0_) /
        energy0_);
    s_thermal_.push_back(thermal / (thermal + flow));
    s_flow_.push_back(flow / (thermal + flow));
    s_mass_.push_back(mass);
    // Physical momentum per particle: rho u~ v_H, v_H = sqrt(2 T_H).
    for (double m : mom) s_momentum_.push_back(m * std::sqrt(2.0) * std::exp(0.5 * lnTH));
}

void ContinuumRun::write_frame(h5::Group& root, double tau_h, double h_next, long steps, long rhs) {
    const auto& g = hydro_.grid();
    const int d = hydro_.dimension();
    const auto n = static_cast<std::uint64_t>(g.points_per_side());
    h5::Dims dims(static_cast<std::size_t>(d), n);
    if (!f_n_) {
        auto fl = root.group("fields");
        fl.attribute("dimension", static_cast<std::int64_t>(d));
        fl.attribute("grid", std::vector<std::int64_t>(static_cast<std::size_t>(d),
                                                       static_cast<std::int64_t>(n)));
        fl.attribute("L", c_.system.L);
        fl.attribute("layout",
                     std::string(d == 2 ? "value[frame][y][x]" : "value[frame][z][y][x]"));
        f_tau_ = fl.series("tau", {});
        f_tau_h_ = fl.series("tau_H", {});
        f_time_ = fl.series("time", {});
        f_lnTH_ = fl.series("ln_T_H", {});
        f_lnE_ = fl.series("ln_energy_ratio", {});
        f_n_ = fl.group("n").series("value", dims);
        f_theta_ = fl.group("theta").series("value", dims);
        f_vort_ = fl.group("vorticity").series("value", dims);
        for (int i = 0; i < d; ++i)
            f_u_.push_back(fl.group(std::string("u") + char('x' + i)).series("value", dims));
        fl.group("n").attribute("description", std::string("number density n (sigma^-d)"));
        fl.group("theta").attribute("description",
                                    std::string("T/T_H: real T = theta exp(ln_T_H)"));
        fl.group("ux").attribute("description", std::string("u/v_H, v_H = sqrt(2 T_H)"));
        fl.group("vorticity")
            .attribute("description",
                       std::string("curl of u/v_H in units of 1/l0 (z component in 3D)"));
    }
    std::vector<spectral::RealField> f(hydro_.field_count());
    for (std::size_t k = 0; k < f.size(); ++k) hydro_.to_real(state_.data(), k, f[k]);
    spectral::RealField out(f[0].size());
    for (std::size_t p = 0; p < out.size(); ++p) out[p] = c_.system.n * std::exp(f[0][p]);
    f_n_->append(out.data());
    for (std::size_t p = 0; p < out.size(); ++p)
        out[p] = std::exp(f[static_cast<std::size_t>(d + 1)][p]);
    f_theta_->append(out.data());
    for (int i = 0; i < d; ++i)
        f_u_[static_cast<std::size_t>(i)].append(f[static_cast<std::size_t>(1 + i)].data());
    // Vorticity d_x u_y - d_y u_x, spectrally.
    spectral::SpectralField ux(hydro_.field(state_.data(), 1),
                               hydro_.field(state_.data(), 1) + g.spectral_size());
    spectral::SpectralField uy(hydro_.field(state_.data(), 2),
                               hydro_.field(state_.data(), 2) + g.spectral_size());
    spectral::SpectralField a, b;
    g.derivative(uy, 0, a);
    g.derivative(ux, 1, b);
    for (std::size_t s = 0; s < a.size(); ++s) a[s] -= b[s];
    g.fft().backward(a, out);
    f_vort_->append(out.data());
    const double tau = hydro_.collision_clock(state_.data()), lnTH = -hydro_.zeta_star() * tau_h;
    write_spectra(root, f, tau);
    const double t = real_time(tau_h);
    f_tau_->append(&tau);
    frame_tau_.push_back(tau);
    f_tau_h_->append(&tau_h);
    f_time_->append(&t);
    f_lnTH_->append(&lnTH);
    double mass, thermal, flow;
    std::vector<double> mom;
    mean_fields(mass, mom, thermal, flow);
    const double lnE = std::log((thermal + flow) / energy0_) + lnTH + ln_energy_offset_;
    f_lnE_->append(&lnE);
    // Every frame is a restart: the full state, the clocks, the first step the integrator takes
    // from here (it is reset at every frame, so a restarted run repeats the same steps), the
    // invariants and the settings that fix the dynamics.
    auto rs = root.group("restart");
    auto fr = rs.group("frame_" + std::to_string(frames_));
    fr.write("state", state_, {static_cast<std::uint64_t>(state_.size())});
    fr.write("momentum_target", momentum_target_,
             {static_cast<std::uint64_t>(momentum_target_.size())});
    fr.attribute("tau_H", tau_h);
    fr.attribute("h_next", h_next);
    fr.attribute("steps", static_cast<std::int64_t>(steps));
    fr.attribute("rhs_evaluations", static_cast<std::int64_t>(rhs));
    fr.attribute("energy0", energy0_);
    fr.attribute("mass0", mass0_);
    fr.attribute("mass_target", mass_target_);
    fr.attribute("ln_energy_offset", ln_energy_offset_);
    fr.attribute("time_offset", time_offset_);
    fr.attribute("time_scale", time_scale_);
    fr.attribute("dynamics", dynamics().dump());
    rs.attribute("latest_frame", static_cast<std::int64_t>(frames_));
    ++frames_;
}

// Shell-averaged S_nn, S_par, S_perp, S_ee of the frame (analysis/structure_factors.hpp) in
// units of T_H: the momentum density n u = n0 rho u~ sqrt(2 T_H), the energy density
// n0 rho T_H (d/2 theta + u~^2).
void ContinuumRun::write_spectra(h5::Group& root, const std::vector<spectral::RealField>& f,
                                 double tau) {
    const int d = hydro_.dimension();
    analysis::GridFields gf;
    gf.d = d;
    gf.M = hydro_.grid().points_per_side();
    gf.L = c_.system.L;
    const std::size_t np = f[0].size(), dd = static_cast<std::size_t>(d);
    gf.n.resize(np);
    gf.g.resize(np * dd);
    gf.energy.resize(np);
    for (std::size_t p = 0; p < np; ++p) {
        const double n = c_.system.n * std::exp(f[0][p]);
        double u2 = 0.0;
        for (std::size_t i = 0; i < dd; ++i) {
            const double u = f[1 + i][p];
            gf.g[p * dd + i] = std::sqrt(2.0) * n * u;
            u2 += u * u;
        }
        gf.n[p] = n;
        gf.energy[p] = n * (0.5 * d * std::exp(f[dd + 1][p]) + u2);
    }
    const auto s = analysis::structure_factors(gf, 1.0);
    const auto shells = static_cast<std::uint64_t>(s.k.size());
    if (!sp_nn_) {
        auto sp = root.group("spectra");
        sp.attribute("description",
                     std::string("shell averages S(k) per particle, velocity and energy in "
                                 "units of T_H (analysis/structure_factors.hpp)"));
        sp.write("k", s.k, {shells});
        std::vector<double> modes(s.modes.begin(), s.modes.end());
        sp.write("modes", modes, {shells});
        sp_tau_ = sp.series("tau", {});
        sp_nn_ = sp.group("nn").series("value", {shells});
        sp_par_ = sp.group("par").series("value", {shells});
        sp_perp_ = sp.group("perp").series("value", {shells});
        sp_ee_ = sp.group("ee").series("value", {shells});
    }
    sp_tau_->append(&tau);
    sp_nn_->append(s.nn.data());
    sp_par_->append(s.par.data());
    sp_perp_->append(s.perp.data());
    sp_ee_->append(s.ee.data());
}

// Everything a restart must share with the run it continues for the steps to repeat exactly.
nlohmann::json ContinuumRun::dynamics() const {
    const auto& h = c_.hydro;
    const auto& in = c_.integrator;
    return {{"system.dimension", c_.system.dimension},
            {"system.L", c_.system.L},
            {"system.phi", c_.system.phi},
            {"system.alpha", c_.system.alpha},
            {"continuum.transport", physics::to_string(h.model.model)},
            {"continuum.grid", h.grid},
            {"continuum.filter_order", h.filter_order},
            {"continuum.mu_term", h.mu_term},
            {"continuum.viscous_heating", h.viscous_heating},
            {"continuum.cooling", h.cooling},
            {"continuum.energy_equation", h.energy_equation},
            {"continuum.equations", h.linearised ? "linearised" : "nonlinear"},
            {"continuum.threads", h.threads},
            {"continuum.integrator", in.method},
            {"continuum.rtol", in.rtol},
            {"continuum.atol", in.atol},
            {"continuum.fixed_step", in.fixed_step},
            {"continuum.fluctuating", h.fluctuating},
            {"continuum.contact_value", h.model.close_packing ? "torquato" : "henderson"},
            {"continuum.tc", h.tc}};
}

// Continues from frame `continuum.initial.frame` (default: the last) of an earlier
// continuum.h5, provided the scene fixes the same dynamics (checked key by key).
void ContinuumRun::load_restart() {
    const auto& ic = c_.initial;
    if (c_.hydro.fluctuating)
        scene_.fail("continuum.initial.kind", "restarts of fluctuating runs are not supported "
                                              "(their random numbers are not stored)");
    try {
        auto file = h5::File::open(ic.path);
        auto rs = file.root().group("restart");
        const std::int64_t latest = rs.attribute_integer("latest_frame");
        const std::int64_t k = ic.frame < 0 ? latest : ic.frame;
        if (k < 0 || k > latest)
            scene_.fail("continuum.initial.frame",
                        ic.path + " has restart frames 0 to " + std::to_string(latest));
        auto fr = rs.group("frame_" + std::to_string(k));
        const auto then = nlohmann::json::parse(fr.attribute_string("dynamics"));
        const auto now = dynamics();
        for (const auto& [key, value] : now.items()) {
            // Files from before the TC model had none: the same as tc = 0.
            if (key == "continuum.tc" && !then.contains(key) && value == 0.0) continue;
            if (!then.contains(key) || then[key] != value)
                scene_.fail(key, "is " + value.dump() + " but " + ic.path + " was run with " +
                                     (then.contains(key) ? then[key].dump() : "(none)"));
        }
        h5::Dims dims;
        state_ = fr.read_doubles("state", &dims);
        if (state_.size() != hydro_.size())
            scene_.fail("continuum.initial.path",
                        ic.path + ": restart state of " + std::to_string(state_.size()) +
                            " values, expected " + std::to_string(hydro_.size()));
        momentum_target_ = fr.read_doubles("momentum_target");
        start_tau_h_ = fr.attribute_double("tau_H");
        start_h_ = fr.attribute_double("h_next");
        start_steps_ = fr.attribute_integer("steps");
        start_rhs_ = fr.attribute_integer("rhs_evaluations");
        energy0_ = fr.attribute_double("energy0");
        mass0_ = fr.attribute_double("mass0");
        mass_target_ = fr.attribute_double("mass_target");
        ln_energy_offset_ = fr.attribute_double("ln_energy_offset");
        time_offset_ = fr.attribute_double("time_offset");
        time_scale_ = fr.attribute_double("time_scale");
        for (double v : state_)
            if (!std::isfinite(v))
                scene_.fail("continuum.initial.path", ic.path + ": restart frame " +
                                                          std::to_string(k) +
                                                          " holds a non-finite value");
        start_tau_ = hydro_.collision_clock(state_.data());
    } catch (const h5::Error& e) {
        scene_.fail("continuum.initial.path", e.what());
    } catch (const nlohmann::json::exception& e) {
        scene_.fail("continuum.initial.path", ic.path + ": unreadable restart settings");
    }
}

// Where the last good state is most extreme: the densest and the coldest grid points.
std::string ContinuumRun::extremes() const {
    const auto& g = hydro_.grid();
    const int n = g.points_per_side(), d = hydro_.dimension();
    std::vector<spectral::RealField> f(static_cast<std::size_t>(d + 2));
    for (std::size_t k = 0; k < f.size(); ++k) hydro_.to_real(state_.data(), k, f[k]);
    std::vector<const double*> u;
    for (int j = 1; j <= d; ++j) u.push_back(f[static_cast<std::size_t>(j)].data());
    const double h = c_.system.L / n;
    auto where = [&](std::size_t p) {
        char buf[96];
        const std::size_t x = p % static_cast<std::size_t>(n),
                          y = (p / static_cast<std::size_t>(n)) % static_cast<std::size_t>(n);
        std::snprintf(buf, sizeof buf, "(x, y) = (%.4g, %.4g) [cell %zu, %zu]", x * h, y * h, x, y);
        return std::string(buf);
    };
    return last_good_state(c_.hydro.model, d, c_.system.phi, f[0].size(), f[0].data(),
                           f.back().data(), u, "T_H", where);
}

void ContinuumRun::write_xdmf() const {
    const auto& g = hydro_.grid();
    if (g.dimension() != 2 || frames_ == 0) return;
    const int n = g.points_per_side();
    const double h = c_.system.L / n;
    std::ostringstream x;
    x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"2.0\">\n<Domain>\n"
      << "<Grid Name=\"continuum\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (std::size_t f = 0; f < frames_; ++f) {
        x << "<Grid Name=\"frame" << f << "\" GridType=\"Uniform\">\n<Time Value=\""
          << frame_tau_[f] << "\"/>\n"
          << "<Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"1 " << n << " " << n << "\"/>\n"
          << "<Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n<DataItem Dimensions=\"3\" "
             "Format=\"XML\">0 0 0</DataItem>\n"
          << "<DataItem Dimensions=\"3\" Format=\"XML\">" << h << " " << h << " " << h
          << "</DataItem>\n</Geometry>\n";
        for (const char* name : {"n", "theta", "ux", "uy", "vorticity"})
            x << "<Attribute Name=\"" << name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
              << xdmf_frame(std::string("/fields/") + name + "/value", static_cast<std::int64_t>(f),
                            static_cast<std::int64_t>(frames_), n, n)
              << "</Attribute>\n";
        x << "</Grid>\n";
    }
    x << "</Grid>\n</Domain>\n</Xdmf>\n";
    write_text_file(out_ / "continuum.xdmf", x.str());
}

std::string ContinuumRun::run() {
    const auto wall_begin = std::chrono::steady_clock::now();
    prepare_output_directory(out_);
    PendingFile pending(out_ / "continuum.h5");
    auto file = h5::File::create(pending.temporary().string());
    auto root = file.root();
    auto par = root.group("parameters");
    par.write("scene", scene_.text());
    par.write("scene_effective", scene_.effective_text());
    par.attribute("kind", std::string("continuum"));
    par.attribute("version", std::string(kVersion));
    par.attribute("l0", hydro_.length_unit());

    const bool restart = c_.initial.kind == "restart";
    if (restart) {
        load_restart();
    } else {
        initial_state();
        double mass0, thermal0, flow0;
        std::vector<double> momentum0;
        mean_fields(mass0, momentum0, thermal0, flow0);
        energy0_ = thermal0 + flow0;
        mass0_ = mass0;
        // From particles: the continuum's initial energy per particle, in the particles' units,
        // over theirs at that frame (smoothing and the dropped grid modes change it a little).
        if (c_.initial.kind == "file")
            ln_energy_offset_ = file_lnE_ + std::log(file_Tp_ * (energy0_ / mass0_) / file_e_);
        mass_target_ = hydro_.mass(state_.data());
        momentum_target_ = hydro_.scaled_momentum(state_.data());
    }

    // Deterministic runs: ARKODE (adaptive or fixed steps). Fluctuating runs: the stochastic
    // RK3 at the fixed step, its random numbers from the scene's seed.
    const bool fluctuating = c_.hydro.fluctuating;
    const bool imex = !fluctuating && is_imex(c_.integrator.method);
    std::optional<TimeIntegrator> integ;
    std::optional<StochasticRk3> srk;
    if (fluctuating) {
        srk.emplace(hydro_, c_.integrator.fixed_step, c_.system.seed * 0x9E3779B97F4A7C15ull + 17);
    } else {
        integ.emplace(
            hydro_.size(), c_.integrator,
            [&](double, const double* y, double* f) {
                imex ? hydro_.explicit_rhs(y, f) : hydro_.rhs(y, f);
            },
            imex ? TimeIntegrator::Rhs(
                       [&](double, const double* y, double* f) { hydro_.implicit_rhs(y, f); })
                 : TimeIntegrator::Rhs{},
            imex ? TimeIntegrator::LinearSolve([&](double gm, const double* b, double* x) {
                hydro_.solve_implicit(gm, b, x);
            })
                 : TimeIntegrator::LinearSolve{});
        integ->reset(start_tau_h_, state_.data(), start_h_);
        integ->add_counts(start_steps_, start_rhs_);
        // Exact mass and momentum after every step (see Hydrodynamics::project); a signal
        // ends the integration after the step it arrives in, however far the next output.
        integ->set_post_step([&](double t, double* y) {
            if (!c_.hydro.linearised) conserve(y, t, mass_target_, momentum_target_);
            if (interrupted()) throw Interruption{};
        });
    }
    auto steps = [&] { return fluctuating ? srk->steps() : integ->steps(); };
    auto rhs_count = [&] {
        return fluctuating ? srk->rhs_evaluations() : integ->rhs_evaluations();
    };
    // The first step after the latest reset, and the step count then: a frame written before
    // any step has been taken passes that step on unchanged.
    double reset_h = start_h_;
    long reset_steps = steps();

    const std::size_t clock = hydro_.clock_index();
    double tau_h = start_tau_h_;
    std::size_t next_field = 0, series_index = 0;
    const double tau_start = hydro_.collision_clock(state_.data());
    while (next_field < c_.fields_tau.size() && c_.fields_tau[next_field] < tau_start - 1e-9)
        ++next_field;
    while (series_index * c_.series_dtau < tau_start - 1e-9) ++series_index;
    std::string status = "tau_end reached", failure;
    Progress bar("continuum", "tau", 0.0, c_.tau_end, progress_);
    const auto run_begin = std::chrono::steady_clock::now();
    while (true) {
        const double tau = hydro_.collision_clock(state_.data());
        if (tau >= series_index * c_.series_dtau - 1e-9) {
            record_series(tau_h);
            while (series_index * c_.series_dtau <= tau + 1e-9) ++series_index;
            // The energy balance of physics.md section 8 holds to the integrator's tolerance;
            // a large residual means the filter is removing the energy of unresolved
            // gradients (or the noise of a fluctuating run is feeding it): say so and stop.
            if (!fluctuating && !c_.hydro.linearised &&
                std::abs(s_balance_.back()) > c_.max_energy_error) {
                status = "failed";
                failure = energy_balance_message(tau, s_balance_.back(), c_.max_energy_error);
                break;
            }
        }
        if (next_field < c_.fields_tau.size() && c_.fields_tau[next_field] <= tau + 1e-9) {
            // Restart the integrator at every frame so that a run continued from this frame
            // takes exactly the steps this one takes (bitwise the same outputs).
            const double h = fluctuating              ? c_.integrator.fixed_step
                             : steps() == reset_steps ? reset_h
                                                      : integ->next_step();
            while (next_field < c_.fields_tau.size() && c_.fields_tau[next_field] <= tau + 1e-9) {
                write_frame(root, tau_h, h, steps(), rhs_count());
                ++next_field;
            }
            if (!fluctuating) integ->reset(tau_h, state_.data(), h);
            reset_h = h;
            reset_steps = steps();
        }
        if (tau >= c_.tau_end - 1e-9) break;
        if (interrupted()) {
            status = "interrupted by a signal";
            break;
        }
        double target = std::min(c_.tau_end, series_index * c_.series_dtau);
        if (next_field < c_.fields_tau.size()) target = std::min(target, c_.fields_tau[next_field]);
        try {
            // Stop exactly where the collision clock reaches the target (root finding); the
            // bound on tau_H only guards against a clock that has stopped.
            if (fluctuating) {
                // Fixed steps until the clock passes the target (no root finding: the frame
                // and series points fall within one step after their tau).
                const double dt = srk->dt();
                const double t_max = tau_h + 10.0 * (target - tau) + 10.0;
                while (hydro_.collision_clock(state_.data()) < target - 1e-12 && tau_h < t_max &&
                       !interrupted()) {
                    const double t_new = tau_h + dt;
                    srk->step(state_.data(), [&](double* y) {
                        if (!c_.hydro.linearised)
                            conserve(y, t_new, mass_target_, momentum_target_);
                    });
                    tau_h = t_new;
                }
            } else {
                tau_h = integ->advance_until(clock, target, tau_h + 10.0 * (target - tau) + 10.0,
                                             state_.data());
                // The state at the root is ARKODE's interpolant between projected steps:
                // project it too.
                if (!c_.hydro.linearised)
                    conserve(state_.data(), tau_h, mass_target_, momentum_target_);
            }
        } catch (const Interruption&) {
            status = "interrupted by a signal"; // the state is that of the last output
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
                      seconds > 0 ? static_cast<double>(steps() - start_steps_) / seconds : 0.0);
        bar.update(hydro_.collision_clock(state_.data()), rate);
    }
    bar.finish();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
    const auto frames = static_cast<std::uint64_t>(s_tau_.size());
    auto put = [&](const std::string& name, const std::vector<double>& v, h5::Dims dims) {
        auto g = root.group("observables/" + name);
        g.write("value", v, dims);
        g.write("tau", s_tau_, {frames});
    };
    put("tau_H", s_tau_h_, {frames});
    put("time", s_t_, {frames});
    put("ln_energy_ratio", s_lnE_, {frames});
    put("thermal_fraction", s_thermal_, {frames});
    put("flow_fraction", s_flow_, {frames});
    put("mass", s_mass_, {frames});
    put("energy_balance", s_balance_, {frames});
    put("momentum", s_momentum_, {frames, static_cast<std::uint64_t>(hydro_.dimension())});
    double mass_drift = 0.0, momentum_drift = 0.0, energy_residual = 0.0;
    for (double b : s_balance_) energy_residual = std::max(energy_residual, std::abs(b));
    for (double m : s_mass_) mass_drift = std::max(mass_drift, std::abs(m / mass0_ - 1.0));
    // Momentum per particle relative to the initial thermal speed sqrt(T0/m) = 1.
    for (std::size_t k = 0; k < s_momentum_.size(); ++k)
        momentum_drift =
            std::max(momentum_drift,
                     std::abs(s_momentum_[k] -
                              s_momentum_[k % static_cast<std::size_t>(hydro_.dimension())]));
    nlohmann::json summary = {
        {"kind", "continuum"},
        {"status", status},
        {"tau", hydro_.collision_clock(state_.data())},
        {"tau_H", tau_h},
        {"t", s_t_.empty() ? 0.0 : s_t_.back()},
        {"ln_energy_ratio", s_lnE_.empty() ? 0.0 : s_lnE_.back()},
        {"steps", steps()},
        {"rhs_evaluations", rhs_count()},
        {"wall_seconds", wall},
        {"mass_drift", mass_drift},
        {"momentum_drift", momentum_drift},
        {"energy_balance_residual", energy_residual},
        {"frames", frames_},
        {"grid", c_.hydro.grid},
        {"integrator", c_.integrator.method},
    };
    if (!failure.empty()) summary["error"] = failure;
    const std::string text =
        finish_outputs(file, par, pending, summary, out_, [this] { write_xdmf(); });
    if (!failure.empty()) throw std::runtime_error(failure);
    return text;
}

} // namespace

std::string run_continuum(const Scene& scene, const ContinuumConfig& config,
                          const std::filesystem::path& out_dir, bool progress) {
    return ContinuumRun(scene, config, out_dir, progress).run();
}

} // namespace granflow::continuum
