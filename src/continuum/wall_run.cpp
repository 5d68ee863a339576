#include "granflow/continuum/wall_run.hpp"

#include "granflow/continuum/diagnosis.hpp"
#include "granflow/continuum/initial_fields.hpp"
#include "granflow/continuum/wall_hydrodynamics.hpp"
#include "run_loop.hpp"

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

// The wall solver's side of the run loop: its state, series, frames and file.
class WallDriver final : public RunDriver {
  public:
    WallDriver(const WallContinuumConfig& c, WallHydrodynamics& h, ContinuumOutput& output)
        : c_(c), h_(h), output_(output), y_(wall_start(h, c)) {
        double thermal0, flow0;
        h_.energy(y_.data(), thermal0, flow0);
        energy0_ = thermal0 + flow0;
        mass0_ = h_.mass(y_.data());
    }
    double* state() { return y_.data(); }
    double mass0() const { return mass0_; }
    double collision_clock() const override { return y_[4 * h_.points()]; }
    std::optional<EnergyCheck> record_series(double tau_h) override;
    void write_frame(double tau_h, double h_next, long steps, long rhs) override;
    bool restarts_at_frames() const override { return false; }
    // The implicit diffusion follows the state: its coefficients are renewed at every output
    // point (the integrator restarts there with the step it would take next).
    void at_output_point(Stepper& stepper, double tau_h) override {
        if (is_imex(c_.integrator.method) && stepper.steps() > 0) {
            h_.set_implicit_coefficients(y_.data());
            stepper.restart(tau_h, stepper.next_step());
        }
    }
    std::string last_good_state() const override;
    std::string finish(const LoopResult& r, const Stepper& stepper);

  private:
    double ln_t_ref(double tau_h) const { return h_.hcs_scaling() ? -h_.zeta_star() * tau_h : 0.0; }
    std::string describe_frames(); // continuum.xdmf's text, its datasets in the file

    const WallContinuumConfig& c_;
    WallHydrodynamics& h_;
    ContinuumOutput& output_;
    std::vector<double> y_;
    double energy0_ = 1.0, mass0_ = 1.0;
    std::vector<double> s_tau_, s_tau_h_, s_lnE_, s_balance_, s_filter_, s_mass_, s_heat_, s_diss_,
        s_momentum_, s_flow_;
    std::vector<double> frame_tau_;
    std::optional<h5::Series> f_tau_, f_tau_h_, f_lnT_, f_n_, f_ux_, f_uy_, f_T_, p_n_, p_T_, p_uy_;
    std::int64_t frames_ = 0;
};

std::optional<EnergyCheck> WallDriver::record_series(double tau_h) {
    double thermal, flow;
    h_.energy(y_.data(), thermal, flow);
    const double lnT = ln_t_ref(tau_h);
    const double E = thermal + flow, W = h_.dissipated(y_.data()), Q = h_.wall_heat(y_.data()),
                 F = h_.filter_energy(y_.data());
    s_tau_.push_back(h_.collision_clock(y_.data()));
    s_tau_h_.push_back(tau_h);
    s_lnE_.push_back(std::log(E / energy0_) + lnT);
    // docs/physics.md section 8 with the walls' heat and the filter's energy:
    // (E + W - Q + F) T_ref = E(0).
    s_balance_.push_back(((E + W - Q + F) * std::exp(lnT) - energy0_) / energy0_);
    s_filter_.push_back(F * std::exp(lnT) / energy0_);
    s_mass_.push_back(h_.mass(y_.data()));
    s_heat_.push_back(Q * std::exp(lnT));
    s_diss_.push_back(W * std::exp(lnT));
    s_flow_.push_back(flow / E);
    const auto p = h_.momentum(y_.data());
    for (double m : p) s_momentum_.push_back(m * std::sqrt(2.0) * std::exp(0.5 * lnT));
    return EnergyCheck{s_balance_.back(), s_filter_.back()};
}

void WallDriver::write_frame(double tau_h, double, long, long) {
    auto& root = output_.root();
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

// continuum.xdmf (io/xdmf.hpp): the lattice of collocation points, where the fields were
// computed, and per frame n, T, u as a vector and its components.
std::string WallDriver::describe_frames() {
    if (frames_ == 0) return {};
    std::vector<std::vector<double>> axes;
    for (int k = 0; k < 2; ++k) {
        axes.push_back(h_.axis(k).x);
        for (double& v : axes.back()) v *= h_.length_unit(); // sigma, as grid/x and grid/y
    }
    io::XdmfSeries x(output_.root(), "continuum.h5", 2);
    x.lattice(axes);
    const std::vector<io::XdmfAttribute> attributes{
        {"n", {"/fields/n/value"}},
        {"T", {"/fields/T/value"}},
        {"u", {"/fields/ux/value", "/fields/uy/value"}, true},
        {"ux", {"/fields/ux/value"}},
        {"uy", {"/fields/uy/value"}}};
    for (std::int64_t f = 0; f < frames_; ++f)
        x.frame(frame_tau_[static_cast<std::size_t>(f)], static_cast<std::uint64_t>(f), attributes);
    return x.text();
}

std::string WallDriver::last_good_state() const {
    const auto nx = static_cast<std::size_t>(h_.axis(0).n);
    auto where = [&](std::size_t p) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "(x, y) = (%.4g, %.4g)",
                      h_.axis(0).x[p % nx] * h_.length_unit(),
                      h_.axis(1).x[p / nx] * h_.length_unit());
        return std::string(buf);
    };
    return continuum::last_good_state(
        c_.hydro.model, 2, c_.system.phi, h_.points(), h_.field(y_.data(), 0),
        h_.field(y_.data(), 3), {h_.field(y_.data(), 1), h_.field(y_.data(), 2)}, "T_ref", where);
}

std::string WallDriver::finish(const LoopResult& r, const Stepper& stepper) {
    const auto frames = static_cast<std::uint64_t>(s_tau_.size());
    auto put = [&](const std::string& name, const std::vector<double>& v, h5::Dims dims,
                   const std::string& what) { output_.put_series(name, v, s_tau_, dims, what); };
    put("tau_H", s_tau_h_, {frames}, "omega0 t (fixed reference) or the HCS clock");
    put("ln_energy_ratio", s_lnE_, {frames}, "ln(E/E(0)), E the energy per particle");
    put("energy_balance", s_balance_, {frames},
        "(E + W - Q + F)/E(0) - 1 (docs/physics.md section 8)");
    put("filter_energy", s_filter_, {frames},
        "energy the filter has taken from the fields (negative: added) over E(0), F in "
        "energy_balance");
    put("mass", s_mass_, {frames}, "<n>/n0");
    put("wall_heat", s_heat_, {frames}, "heat the walls gave, per particle, units of T0");
    put("dissipated", s_diss_, {frames}, "energy lost in collisions, per particle, units of T0");
    put("flow_fraction", s_flow_, {frames}, "flow share of the energy");
    put("momentum", s_momentum_, {frames, 2}, "momentum per particle, units of sqrt(m T0)");
    output_.put_step_series(r.steps);
    double mass_drift = 0.0, residual = 0.0;
    for (double m : s_mass_) mass_drift = std::max(mass_drift, std::abs(m / mass0_ - 1.0));
    for (double b : s_balance_) residual = std::max(residual, std::abs(b));
    auto summary =
        loop_summary(r, stepper, collision_clock(), output_.seconds(), c_.integrator.method);
    summary["boundary"] = c_.hydro.walls.kind;
    summary["scaling"] = h_.hcs_scaling() ? "hcs" : "fixed";
    summary["ln_energy_ratio"] = s_lnE_.empty() ? 0.0 : s_lnE_.back();
    summary["wall_heat_per_particle"] = s_heat_.empty() ? 0.0 : s_heat_.back();
    summary["mass_drift"] = mass_drift;
    summary["energy_balance_residual"] = residual;
    summary["filter_energy"] = s_filter_.empty() ? 0.0 : s_filter_.back();
    summary["frames"] = frames_;
    summary["grid"] = std::vector<int>(c_.hydro.grid.begin(), c_.hydro.grid.end());
    return output_.finish(summary, describe_frames());
}

} // namespace

std::string run_wall_continuum(const WallContinuumConfig& c, const std::filesystem::path& out_dir,
                               bool progress) {
    WallHydrodynamics h(c.hydro);
    ContinuumOutput output(out_dir, c.scene, h.length_unit());
    auto& par = output.parameters();
    par.attribute("boundary", c.hydro.walls.kind);
    par.attribute("scaling", std::string(h.hcs_scaling() ? "hcs" : "fixed"));
    {
        auto g = output.root().group("grid");
        for (int k = 0; k < 2; ++k) {
            const auto& ax = h.axis(k);
            std::vector<double> x(ax.x), w(ax.weight);
            for (double& v : x) v *= h.length_unit(); // sigma
            for (double& v : w) v *= h.length_unit();
            const std::string name = k == 0 ? "x" : "y";
            g.write(name, x, {static_cast<std::uint64_t>(x.size())});
            g.write(name + "_weight", w, {static_cast<std::uint64_t>(w.size())});
            g.attribute(name + "_kind", ax.name());
        }
    }
    WallDriver driver(c, h, output);
    h.set_implicit_coefficients(driver.state());
    SplitRhs rhs;
    if (is_imex(c.integrator.method)) {
        rhs.explicit_part = [&](double, const double* s, double* f) { h.explicit_rhs(s, f); };
        rhs.implicit_part = [&](double, const double* s, double* f) { h.implicit_rhs(s, f); };
        rhs.solve = [&](double g, const double* b, double* x) { h.solve_implicit(g, b, x); };
    } else {
        rhs.explicit_part = [&](double, const double* s, double* f) { h.rhs(s, f); };
    }
    const double mass0 = driver.mass0();
    ArkodeStepper stepper(h.size(), c.integrator, std::move(rhs), driver.state(), 4 * h.points(),
                          [&h, mass0](double, double* s) { h.project(s, mass0); });
    stepper.restart(0.0, 0.0);
    LoopSettings settings{&c, true, "continuum (walls)", progress};
    const auto result = run_loop(driver, stepper, 0.0, settings);
    const std::string text = driver.finish(result, stepper);
    if (!result.failure.empty()) throw std::runtime_error(result.failure);
    return text;
}

} // namespace granflow::continuum
