#include "granflow/continuum/continuum_run.hpp"
#include "granflow/continuum/diagnosis.hpp"
#include "granflow/continuum/initial_fields.hpp"
#include "run_loop.hpp"

#include "granflow/analysis/structure_factors.hpp"
#include "granflow/input_error.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/io/xdmf.hpp"
#include "granflow/output.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

namespace granflow::continuum {

namespace {

// y onto the initial mass and scaled momentum at tau_H (the scaled momentum grows as
// exp(zeta*/2 tau_H): v_H decays while the physical momentum is constant).
void project_invariants(const Hydrodynamics& hydro, double mass_target,
                        std::vector<double> momentum_target, double tau_h, double* y) {
    for (double& p : momentum_target) p *= std::exp(0.5 * hydro.zeta_star() * tau_h);
    hydro.project(y, mass_target, momentum_target);
}

// The right-hand sides ARKODE integrates: the whole tendency (ERK) or its ImEx split.
SplitRhs split_rhs(const Hydrodynamics& hydro, Method method) {
    SplitRhs rhs;
    if (is_imex(method)) {
        rhs.explicit_part = [&hydro](double, const double* y, double* f) {
            hydro.explicit_rhs(y, f);
        };
        rhs.implicit_part = [&hydro](double, const double* y, double* f) {
            hydro.implicit_rhs(y, f);
        };
        rhs.solve = [&hydro](double g, const double* b, double* x) {
            hydro.solve_implicit(g, b, x);
        };
        rhs.precondition = [&hydro](const double* y) { hydro.precondition_at(y); };
    } else {
        rhs.explicit_part = [&hydro](double, const double* y, double* f) { hydro.rhs(y, f); };
    }
    return rhs;
}

// The periodic solver's side of the run loop: its state, series, frames and file.
class PeriodicDriver final : public RunDriver {
  public:
    PeriodicDriver(const ContinuumConfig& c, const Hydrodynamics& hydro, PeriodicStart start,
                   ContinuumOutput& output)
        : c_(c), hydro_(hydro), start_(std::move(start)), state_(std::move(start_.state)),
          output_(output), dynamics_(restart_dynamics(c)) {}

    double* state() { return state_.data(); }
    const PeriodicStart& start() const { return start_; }
    double collision_clock() const override { return state_[hydro_.clock_index()]; }
    std::optional<EnergyCheck> record_series(double tau_h) override;
    void write_frame(double tau_h, double h_next, long steps, long rhs) override;
    bool restarts_at_frames() const override { return true; }
    std::string last_good_state() const override;
    // Projects y onto the initial mass and momentum; the scaled momentum grows as
    // exp(zeta*/2 tau_H) because v_H decays while the physical momentum is constant.
    void conserve(double* y, double tau_h) const {
        if (c_.hydro.linearised) return;
        project_invariants(hydro_, start_.mass_target, start_.momentum_target, tau_h, y);
    }
    // The series into the file and the summary.
    std::string finish(const LoopResult& r, const Stepper& stepper);

  private:
    // Real time at HCS clock tau_H: dt = dtau_H/omega_H, omega_H = omega0 exp(-gamma0 tau_H),
    // in units sigma/sqrt(T0/m) of the initial temperature: from a particle frame the clock
    // starts at that frame's t and omega0 is taken at its real temperature.
    double real_time(double tau_h) const {
        const double g0 = 0.5 * hydro_.zeta_star();
        const double omega0 = c_.hydro.model.collision_frequency(c_.system.n, 1.0);
        const double t = g0 > 0 ? std::expm1(g0 * tau_h) / (g0 * omega0) : tau_h / omega0;
        return start_.time_offset + start_.time_scale * t;
    }
    void write_spectra(h5::Group& root, const std::vector<spectral::RealField>& f, double tau);
    std::string describe_frames(); // continuum.xdmf's text, its datasets in the file

    const ContinuumConfig& c_;
    const Hydrodynamics& hydro_;
    PeriodicStart start_;
    std::vector<double> state_;
    ContinuumOutput& output_;
    std::string dynamics_;
    std::vector<double> s_balance_, s_filter_, s_limits_, s_store_, s_potential_;
    std::vector<double> s_tau_, s_tau_h_, s_t_, s_lnE_, s_thermal_, s_flow_, s_mass_, s_momentum_;
    std::optional<h5::Series> f_tau_, f_tau_h_, f_time_, f_lnTH_, f_lnE_, f_n_, f_theta_, f_vort_;
    std::optional<h5::Series> sp_tau_, sp_nn_, sp_par_, sp_perp_, sp_ee_;
    std::vector<h5::Series> f_u_;
    std::size_t frames_ = 0;
    std::vector<double> frame_tau_;
};

std::optional<EnergyCheck> PeriodicDriver::record_series(double tau_h) {
    const auto m = field_means(hydro_, state_.data());
    const double mass = m.mass, thermal = m.thermal, flow = m.flow;
    const double lnTH = -hydro_.zeta_star() * tau_h;
    s_tau_.push_back(hydro_.collision_clock(state_.data()));
    s_tau_h_.push_back(tau_h);
    s_t_.push_back(real_time(tau_h));
    s_lnE_.push_back(std::log((thermal + flow) / start_.energy0) + lnTH + start_.ln_energy_offset);
    // Energy balance: (E + W + S + F) T_H = E(0), relative residual (hydrodynamics.hpp:
    // dissipated, packing_store, filter_energy).
    const double filtered = hydro_.filter_energy(state_.data());
    s_balance_.push_back(((thermal + flow + hydro_.dissipated(state_.data()) +
                           hydro_.packing_store(state_.data()) + filtered) *
                              std::exp(lnTH) -
                          start_.energy0) /
                         start_.energy0);
    s_filter_.push_back(filtered * std::exp(lnTH) / start_.energy0);
    s_store_.push_back(hydro_.packing_store(state_.data()) / (thermal + flow));
    s_potential_.push_back(hydro_.packing_potential(state_.data()) / (thermal + flow));
    s_thermal_.push_back(thermal / (thermal + flow));
    const auto lim = hydro_.step_limits(state_.data(), is_imex(c_.integrator.method));
    s_limits_.insert(s_limits_.end(), {lim.advective, lim.diffusive, lim.cooling, lim.shock});
    s_flow_.push_back(flow / (thermal + flow));
    s_mass_.push_back(mass);
    // Physical momentum per particle: rho u~ v_H, v_H = sqrt(2 T_H).
    for (double p : m.momentum) s_momentum_.push_back(p * std::sqrt(2.0) * std::exp(0.5 * lnTH));
    // Linearised runs have no energy balance. Fluctuating ones keep it: their random fluxes
    // move energy between flow and heat and create none.
    if (c_.hydro.linearised) return std::nullopt;
    return EnergyCheck{s_balance_.back(), s_filter_.back()};
}

void PeriodicDriver::write_frame(double tau_h, double h_next, long steps, long rhs) {
    auto& root = output_.root();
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
    const auto m = field_means(hydro_, state_.data());
    const double lnE =
        std::log((m.thermal + m.flow) / start_.energy0) + lnTH + start_.ln_energy_offset;
    f_lnE_->append(&lnE);
    // Every frame is a restart: the full state, the clocks, the first step the integrator takes
    // from here (it is reset at every frame, so a restarted run repeats the same steps), the
    // invariants and the settings that fix the dynamics.
    auto rs = root.group("restart");
    auto fr = rs.group("frame_" + std::to_string(frames_));
    fr.write("state", state_, {static_cast<std::uint64_t>(state_.size())});
    fr.write("momentum_target", start_.momentum_target,
             {static_cast<std::uint64_t>(start_.momentum_target.size())});
    fr.attribute("tau_H", tau_h);
    fr.attribute("h_next", h_next);
    fr.attribute("steps", static_cast<std::int64_t>(steps));
    fr.attribute("rhs_evaluations", static_cast<std::int64_t>(rhs));
    fr.attribute("energy0", start_.energy0);
    fr.attribute("mass0", start_.mass0);
    fr.attribute("mass_target", start_.mass_target);
    fr.attribute("ln_energy_offset", start_.ln_energy_offset);
    fr.attribute("time_offset", start_.time_offset);
    fr.attribute("time_scale", start_.time_scale);
    fr.attribute("dynamics", dynamics_);
    std::string scalars;
    for (const auto& name : hydro_.scalar_names()) scalars += (scalars.empty() ? "" : ",") + name;
    fr.attribute("scalars", scalars);
    rs.attribute("latest_frame", static_cast<std::int64_t>(frames_));
    ++frames_;
}

// Shell-averaged S_nn, S_par, S_perp, S_ee of the frame (analysis/structure_factors.hpp) in
// units of T_H: the momentum density n u = n0 rho u~ sqrt(2 T_H), the energy density
// n0 rho T_H (d/2 theta + u~^2).
void PeriodicDriver::write_spectra(h5::Group& root, const std::vector<spectral::RealField>& f,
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

// Where the last good state is most extreme: the densest and the coldest grid points.
std::string PeriodicDriver::last_good_state() const {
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
    const ClosureInUse closure{c_.hydro.shock_viscosity > 0, c_.hydro.packing_pressure > 0,
                               c_.hydro.packing_limit,
                               c_.hydro.knudsen_limit * h / hydro_.length_unit()};
    return continuum::last_good_state(c_.hydro.model, d, c_.system.phi, f[0].size(), f[0].data(),
                                      f.back().data(), u, "T_H", where, closure);
}

// continuum.xdmf (io/xdmf.hpp): the lattice of collocation points and, per frame, n, theta, the
// vorticity, u as a vector and its components, as virtual datasets over the frames' fields.
std::string PeriodicDriver::describe_frames() {
    const auto& g = hydro_.grid();
    const int d = g.dimension();
    if (frames_ == 0) return {};
    const int n = g.points_per_side();
    std::vector<double> axis(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) axis[static_cast<std::size_t>(i)] = c_.system.L * i / n;
    io::XdmfSeries x(output_.root(), "continuum.h5", d);
    x.lattice(std::vector<std::vector<double>>(static_cast<std::size_t>(d), axis));
    std::vector<io::XdmfAttribute> attributes{{"n", {"/fields/n/value"}},
                                              {"theta", {"/fields/theta/value"}},
                                              {"vorticity", {"/fields/vorticity/value"}},
                                              {"u", {}, true}};
    for (int i = 0; i < d; ++i) {
        const std::string name = std::string("u") + char('x' + i);
        attributes[3].sources.push_back("/fields/" + name + "/value");
        attributes.push_back({name, {"/fields/" + name + "/value"}});
    }
    for (std::size_t f = 0; f < frames_; ++f) x.frame(frame_tau_[f], f, attributes);
    return x.text();
}

std::string PeriodicDriver::finish(const LoopResult& r, const Stepper& stepper) {
    const auto frames = static_cast<std::uint64_t>(s_tau_.size());
    auto put = [&](const std::string& name, const std::vector<double>& v, h5::Dims dims) {
        output_.put_series(name, v, s_tau_, dims);
    };
    put("tau_H", s_tau_h_, {frames});
    put("time", s_t_, {frames});
    put("ln_energy_ratio", s_lnE_, {frames});
    put("thermal_fraction", s_thermal_, {frames});
    put("flow_fraction", s_flow_, {frames});
    put("mass", s_mass_, {frames});
    put("energy_balance", s_balance_, {frames});
    if (hydro_.books_filter())
        output_.put_series("filter_energy", s_filter_, s_tau_, {frames},
                           "energy the spectral filter has taken from the fields since tau = 0 "
                           "(negative: added) over E(0), booked in energy_balance");
    put("momentum", s_momentum_, {frames, static_cast<std::uint64_t>(hydro_.dimension())});
    output_.put_step_series(r.steps);
    if (start_.handover) {
        // What the start's filter kept and removed of each shell (handover_filter.hpp).
        const auto& h = *start_.handover;
        auto g = output_.root().group("initial_smoothing");
        const h5::Dims dims{static_cast<std::uint64_t>(h.k.size())};
        g.write("k", h.k, dims);
        g.write("flow_kept", h.flow_kept, dims);
        g.write("density_kept", h.density_kept, dims);
        g.write("flow_energy", h.flow_energy, dims);
        g.write("flow_energy_removed", h.flow_energy_removed, dims);
        if (!h.flow_noise.empty()) g.write("flow_noise", h.flow_noise, dims);
        if (!h.transverse_gain.empty()) {
            g.write("transverse_gain", h.transverse_gain, dims);
            g.write("longitudinal_gain", h.longitudinal_gain, dims);
        }
        g.attribute("filter", h.filter);
        g.attribute("k_c", h.k_c);
        g.attribute("flow_energy_total", h.flow_energy_total);
        g.attribute("flow_energy_removed_total", h.flow_energy_removed_total);
        if (!h.flow_noise.empty()) g.attribute("flow_noise_total", h.flow_noise_total);
        g.attribute(
            "description",
            std::string("per shell m = |k| L/(2 pi), k in 1/sigma: the share of the velocity "
                        "power (flow_kept) and density power (density_kept; of ln rho for the "
                        "Gaussian) the start's filter kept; the flow energy before it "
                        "(flow_energy), removed by it (flow_energy_removed, returned as heat) "
                        "and the noise's expected share (flow_noise: the particles' sampling "
                        "noise, or a fluctuating continuum's cell noise), per particle in units "
                        "of T_H; "
                        "wiener/subtraction: the per-shell gains of the transverse and "
                        "longitudinal velocity; k_c: shells below it kept whole "
                        "(keep_unstable), 0: all smoothed; totals include the grid's corners"));
    }
    if (start_.regrid_from != 0) {
        // A restart carried over from another grid (initial_fields.hpp).
        auto g = output_.root().group("initial_regrid");
        g.attribute("from_grid", static_cast<std::int64_t>(start_.regrid_from));
        g.attribute("flow_kept", start_.regrid_flow_kept);
        g.attribute("heat", start_.regrid_heat);
        g.attribute("description",
                    std::string("restart from a frame on from_grid: the share of the flow energy "
                                "this grid kept, and the energy moved to the heat over the total "
                                "(mass, momentum and energy restored)"));
    }
    if (hydro_.packing_on()) {
        output_.put_series("packing_store", s_store_, s_tau_, {frames},
                           "energy held by the packed-phase pressure over the gas's energy E");
        output_.put_series("packing_potential", s_potential_, s_tau_, {frames},
                           "the packed-phase pressure's potential <psi(n)> over E");
    }
    output_.put_series("step_limits", s_limits_, s_tau_, {frames, 4},
                       "explicit step limits in tau_H (hydrodynamics.hpp StepLimits): "
                       "advective, diffusive, cooling, shock");
    double mass_drift = 0.0, momentum_drift = 0.0, energy_residual = 0.0;
    for (double b : s_balance_) energy_residual = std::max(energy_residual, std::abs(b));
    for (double m : s_mass_) mass_drift = std::max(mass_drift, std::abs(m / start_.mass0 - 1.0));
    // Momentum per particle relative to the initial thermal speed sqrt(T0/m) = 1.
    for (std::size_t k = 0; k < s_momentum_.size(); ++k)
        momentum_drift =
            std::max(momentum_drift,
                     std::abs(s_momentum_[k] -
                              s_momentum_[k % static_cast<std::size_t>(hydro_.dimension())]));
    auto summary =
        loop_summary(r, stepper, collision_clock(), output_.seconds(), c_.integrator.method);
    summary["t"] = s_t_.empty() ? 0.0 : s_t_.back();
    summary["ln_energy_ratio"] = s_lnE_.empty() ? 0.0 : s_lnE_.back();
    summary["mass_drift"] = mass_drift;
    summary["momentum_drift"] = momentum_drift;
    summary["energy_balance_residual"] = energy_residual;
    if (hydro_.books_filter())
        summary["filter_energy"] = s_filter_.empty() ? 0.0 : s_filter_.back();
    if (start_.handover) {
        // The start's filter: the flow energy it removed (as heat) against the sampling noise's.
        const auto& h = *start_.handover;
        summary["handover"] = {{"filter", h.filter},
                               {"flow_energy", h.flow_energy_total},
                               {"flow_energy_removed", h.flow_energy_removed_total}};
        if (!h.flow_noise.empty()) summary["handover"]["flow_noise"] = h.flow_noise_total;
    }
    // Fluctuating runs: the uniform temperature factors c that kept the total energy through
    // the random fluxes (the second-order rest of their local exchange), sum ln c, sum |ln c|.
    if (c_.hydro.fluctuating) {
        summary["noise_energy_correction"] = hydro_.noise_energy_correction();
        summary["noise_energy_correction_abs"] = hydro_.noise_energy_correction_abs();
        summary["nyquist_energy_correction"] = hydro_.nyquist_energy_correction();
        summary["noise_splits"] = hydro_.noise_splits();
    }
    summary["frames"] = frames_;
    summary["grid"] = c_.hydro.grid;
    return output_.finish(summary, describe_frames());
}

// The run loop's driver on several ranks. The stepper advances each rank's share of the state
// with the distributed solver; at every output point the shares are gathered into rank 0's
// one-rank driver (PeriodicDriver, with a one-rank solver for the outputs), which writes
// continuum.h5 exactly as a one-rank run does. What the loop decides on (the clock, the
// energy residual) is rank 0's, broadcast.
class DistributedDriver final : public RunDriver {
  public:
    DistributedDriver(const Hydrodynamics& dist, std::vector<double>& local, PeriodicDriver* root)
        : dist_(dist), local_(local), root_(root) {}
    double collision_clock() const override {
        const auto& comm = dist_.communicator();
        return comm.broadcast(comm.root() ? local_[dist_.clock_index()] : 0.0);
    }
    std::optional<EnergyCheck> record_series(double tau_h) override {
        sync();
        double r[2] = {std::nan(""), 0.0};
        if (root_) {
            if (const auto v = root_->record_series(tau_h)) {
                r[0] = v->residual;
                r[1] = v->filter;
            }
        }
        for (double& x : r) x = dist_.communicator().broadcast(x);
        if (std::isnan(r[0])) return std::nullopt;
        return EnergyCheck{r[0], r[1]};
    }
    void write_frame(double tau_h, double h_next, long steps, long rhs) override {
        sync();
        if (root_) root_->write_frame(tau_h, h_next, steps, rhs);
    }
    bool restarts_at_frames() const override { return true; }
    std::string last_good_state() const override {
        sync();
        return root_ ? root_->last_good_state() : std::string();
    }

  private:
    // Rank 0's one-rank state from every rank's share.
    void sync() const {
        auto global = dist_.gather_state(local_.data());
        if (root_) std::copy(global.begin(), global.end(), root_->state());
    }
    const Hydrodynamics& dist_;
    std::vector<double>& local_;
    PeriodicDriver* root_;
};

// A periodic run on several ranks (parallel/communicator.hpp). Rank 0 builds the start with a
// one-rank solver (the same start as a one-rank run) and shares it out; every rank integrates
// its slab; rank 0 writes the outputs. Returns the summary on rank 0, "" elsewhere.
std::string run_distributed(const ContinuumConfig& c, const std::filesystem::path& out_dir,
                            bool progress, const parallel::Communicator& comm) {
    if (c.hydro.fluctuating)
        throw InputError("continuum.fluctuating = true runs on one rank only (its random "
                         "numbers are drawn per grid point of the whole box)");
    const Hydrodynamics dist(c.hydro, comm);
    std::unique_ptr<Hydrodynamics> serial;
    std::unique_ptr<ContinuumOutput> output;
    std::unique_ptr<PeriodicDriver> root;
    // An input error seen on rank 0 alone (the start's files) stops every rank.
    std::string error;
    if (comm.root()) {
        try {
            // The one-rank solver of the outputs: its fields and means, no right-hand sides.
            serial =
                std::make_unique<Hydrodynamics>(c.hydro, parallel::Communicator::single(), false);
            output = std::make_unique<ContinuumOutput>(out_dir, c.scene, serial->length_unit());
            root =
                std::make_unique<PeriodicDriver>(c, *serial, periodic_start(*serial, c), *output);
        } catch (const InputError& e) {
            error = e.what();
        }
    }
    if (comm.max(error.empty() ? 0 : 1)) {
        if (comm.root()) throw InputError(error);
        throw parallel::SilentError{2};
    }
    // What every rank needs of the start: clocks, counts and the invariants' targets.
    std::vector<double> head(5 + static_cast<std::size_t>(c.system.dimension), 0.0);
    if (root) {
        const auto& st = root->start();
        head = {st.tau_h, st.first_step, static_cast<double>(st.steps),
                static_cast<double>(st.rhs_evaluations), st.mass_target};
        head.insert(head.end(), st.momentum_target.begin(), st.momentum_target.end());
    }
    comm.broadcast(head.data(), head.size());
    const double tau_h0 = head[0], first_step = head[1], mass_target = head[4];
    const std::vector<double> momentum_target(head.begin() + 5, head.end());
    std::vector<double> local(dist.size());
    dist.scatter_state(root ? root->state() : nullptr, local.data());
    auto project = [&](double t, double* y) {
        if (!c.hydro.linearised) project_invariants(dist, mass_target, momentum_target, t, y);
    };
    ArkodeStepper stepper(dist.size(), c.integrator, split_rhs(dist, c.integrator.method),
                          local.data(), dist.clock_index(), project, comm);
    stepper.restart(tau_h0, first_step);
    stepper.add_counts(static_cast<long>(head[2]), static_cast<long>(head[3]));
    DistributedDriver driver(dist, local, root.get());
    LoopSettings settings{&c, true, "continuum", progress};
    settings.comm = &comm;
    const auto result = run_loop(driver, stepper, tau_h0, settings);
    std::string text;
    if (root) text = root->finish(result, stepper);
    if (!result.failure.empty()) {
        if (comm.root()) throw std::runtime_error(result.failure);
        throw parallel::SilentError{1};
    }
    return text;
}

} // namespace

std::string run_continuum(const ContinuumConfig& c, const std::filesystem::path& out_dir,
                          bool progress) {
    const auto& world = parallel::Communicator::world();
    for (const auto& note : {grid_note(c), knudsen_note(c)})
        if (!note.empty() && world.root()) std::fprintf(stderr, "%s\n", note.c_str());
    if (world.distributed()) return run_distributed(c, out_dir, progress, world);
    const Hydrodynamics hydro(c.hydro);
    ContinuumOutput output(out_dir, c.scene, hydro.length_unit());
    PeriodicDriver driver(c, hydro, periodic_start(hydro, c), output);
    const PeriodicStart& start = driver.start();
    // Deterministic runs: ARKODE (adaptive or fixed steps). Fluctuating runs: the stochastic
    // RK3 at the fixed step, its random numbers from the scene's seed.
    auto project = [&driver](double t, double* y) { driver.conserve(y, t); };
    std::unique_ptr<Stepper> stepper;
    if (c.hydro.fluctuating) {
        stepper = std::make_unique<StochasticStepper>(hydro, c.integrator.fixed_step,
                                                      c.system.seed * 0x9E3779B97F4A7C15ull + 17,
                                                      driver.state(), project);
    } else {
        auto ark = std::make_unique<ArkodeStepper>(hydro.size(), c.integrator,
                                                   split_rhs(hydro, c.integrator.method),
                                                   driver.state(), hydro.clock_index(), project);
        ark->restart(start.tau_h, start.first_step);
        ark->add_counts(start.steps, start.rhs_evaluations);
        stepper = std::move(ark);
    }
    LoopSettings settings{&c, true, "continuum", progress};
    if (c.hydro.fluctuating) {
        // Too few particles per cell make the fields too rough for the step (docs/physics.md
        // section 4: measured limits).
        const double per_cell = physics::number_density(c.system.dimension, c.system.phi) *
                                std::pow(c.system.L / c.hydro.grid, c.system.dimension);
        char why[240];
        std::snprintf(why, sizeof why,
                      "%.3g particles per cell are too few for fluctuating hydrodynamics on this "
                      "grid (use larger cells)",
                      per_cell);
        settings.unbalanced = why;
        if (per_cell < 10) settings.hint = std::string(" (") + why + ")";
    }
    const auto result = run_loop(driver, *stepper, start.tau_h, settings);
    const std::string text = driver.finish(result, *stepper);
    if (!result.failure.empty()) throw std::runtime_error(result.failure);
    return text;
}

} // namespace granflow::continuum
