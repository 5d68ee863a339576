#include "run_loop.hpp"

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/stochastic_integrator.hpp"
#include "granflow/interrupt.hpp"
#include "granflow/progress.hpp"
#include "granflow/version.hpp"

#include <algorithm>
#include <cstdio>

namespace granflow::continuum {

bool interrupted_on_any(const parallel::Communicator& comm) {
    return comm.max(interrupted() ? 1 : 0) != 0;
}

ArkodeStepper::ArkodeStepper(std::size_t n, const IntegratorConfig& config, SplitRhs rhs,
                             double* state, std::size_t clock_index, Projection project,
                             const parallel::Communicator& comm)
    : integ_(n, config, std::move(rhs.explicit_part), std::move(rhs.implicit_part),
             std::move(rhs.solve), comm, std::move(rhs.precondition)),
      comm_(comm), y_(state), clock_(clock_index), project_(std::move(project)) {
    // Exact invariants after every step; a signal ends the integration after the step it
    // arrives in, however far the next output (on every rank after the same step).
    integ_.set_post_step([this](double t, double* y) {
        project_(t, y);
        if (interrupted_on_any(comm_)) throw Interruption{};
    });
}

double ArkodeStepper::advance(double target, double /*tau_h*/, double t_max) {
    // Stop exactly where the collision clock reaches the target (root finding).
    const double t = integ_.advance_until(clock_, target, t_max, y_);
    // The state at the root is ARKODE's interpolant between projected steps: project it too.
    project_(t, y_);
    return t;
}

void ArkodeStepper::restart(double tau_h, double h) {
    integ_.reset(tau_h, y_, h);
    reset_h_ = h;
    reset_steps_ = integ_.steps();
}

double ArkodeStepper::restart_step() const {
    // A frame written before any step since the last restart passes that step on unchanged.
    return integ_.steps() == reset_steps_ ? reset_h_ : integ_.next_step();
}

StochasticStepper::StochasticStepper(const Hydrodynamics& hydro, double dt, std::uint64_t seed,
                                     double* state, Projection project)
    : hydro_(hydro), srk_(std::make_unique<StochasticRk3>(hydro, dt, seed)), y_(state),
      project_(std::move(project)) {}
StochasticStepper::~StochasticStepper() = default;

double StochasticStepper::advance(double target, double tau_h, double t_max) {
    const double dt = srk_->dt();
    while (hydro_.collision_clock(y_) < target - 1e-12 && tau_h < t_max && !interrupted()) {
        const double t_new = tau_h + dt;
        srk_->step(y_, [&](double* y) { project_(t_new, y); });
        tau_h = t_new;
    }
    return tau_h;
}
double StochasticStepper::restart_step() const {
    return srk_->dt();
}
long StochasticStepper::steps() const {
    return srk_->steps();
}
long StochasticStepper::rhs_evaluations() const {
    return srk_->rhs_evaluations();
}

LoopResult run_loop(RunDriver& driver, Stepper& stepper, double tau_h, const LoopSettings& s) {
    const RunSettings& c = *s.run;
    LoopResult r;
    std::size_t next_field = 0, series_index = 0;
    const double tau_start = driver.collision_clock();
    while (next_field < c.fields_tau.size() && c.fields_tau[next_field] < tau_start - 1e-9)
        ++next_field;
    while (series_index * c.series_dtau < tau_start - 1e-9) ++series_index;
    const long steps_at_start = stepper.steps();
    // From the run's own start (a restart's frame), so that the time left is this run's.
    Progress bar(s.label, "tau", tau_start, c.tau_end, s.progress && s.comm->root());
    const auto run_begin = std::chrono::steady_clock::now();
    while (true) {
        const double tau = driver.collision_clock();
        if (tau >= series_index * c.series_dtau - 1e-9) {
            const auto check = driver.record_series(tau_h);
            auto& st = r.steps;
            st.tau.push_back(tau);
            st.steps.push_back(static_cast<double>(stepper.steps()));
            st.rhs_evaluations.push_back(static_cast<double>(stepper.rhs_evaluations()));
            st.rejected.push_back(static_cast<double>(stepper.error_test_failures()));
            st.next_step.push_back(stepper.next_step());
            while (series_index * c.series_dtau <= tau + 1e-9) ++series_index;
            // The energy balance (docs/physics.md section 8) holds to the integrator's
            // tolerance; a large residual, or a filter that has taken a large share of the
            // energy, means unresolved gradients: say so and stop.
            if (s.check_energy && check &&
                std::max(std::abs(check->residual), std::abs(check->filter)) > c.max_energy_error) {
                char msg[480];
                if (std::abs(check->residual) > c.max_energy_error)
                    std::snprintf(msg, sizeof msg,
                                  "continuum: stopped at tau = %.6g: energy balance broken by "
                                  "%.3g (the filter's energy, booked in it: %.3g of E(0); "
                                  "continuum.max_energy_error = %.3g): %s",
                                  tau, check->residual, check->filter, c.max_energy_error,
                                  s.unbalanced.c_str());
                else
                    std::snprintf(msg, sizeof msg,
                                  "continuum: stopped at tau = %.6g: the spectral filter has "
                                  "taken %.3g of the initial energy (negative: added) "
                                  "(continuum.max_energy_error = %.3g): %s",
                                  tau, check->filter, c.max_energy_error, s.unbalanced.c_str());
                r.status = "failed";
                r.failure = msg;
                break;
            }
        }
        if (next_field < c.fields_tau.size() && c.fields_tau[next_field] <= tau + 1e-9) {
            const double h = stepper.restart_step();
            while (next_field < c.fields_tau.size() && c.fields_tau[next_field] <= tau + 1e-9) {
                driver.write_frame(tau_h, h, stepper.steps(), stepper.rhs_evaluations());
                ++next_field;
            }
            if (driver.restarts_at_frames()) stepper.restart(tau_h, h);
        }
        driver.at_output_point(stepper, tau_h);
        if (tau >= c.tau_end - 1e-9) break;
        if (interrupted_on_any(*s.comm)) {
            r.status = "interrupted by a signal";
            break;
        }
        double target = std::min(c.tau_end, series_index * c.series_dtau);
        if (next_field < c.fields_tau.size()) target = std::min(target, c.fields_tau[next_field]);
        try {
            // The bound on tau_H only guards against a clock that has stopped.
            tau_h = stepper.advance(target, tau_h, tau_h + 10.0 * (target - tau) + 10.0);
        } catch (const Interruption&) {
            r.status = "interrupted by a signal"; // the state is that of the last output
            break;
        } catch (const std::exception& e) {
            r.status = "failed";
            r.failed_at_tau = tau;
            r.failure = std::string("continuum: stopped at tau = ") + std::to_string(tau) + ": " +
                        e.what() + "; last good state: " + driver.last_good_state() + s.hint;
            break;
        }
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - run_begin).count();
        char rate[64];
        std::snprintf(rate, sizeof rate, "%.1f steps/s",
                      seconds > 0 ? static_cast<double>(stepper.steps() - steps_at_start) / seconds
                                  : 0.0);
        bar.update(driver.collision_clock(), rate);
    }
    bar.finish();
    r.tau_h = tau_h;
    return r;
}

ContinuumOutput::ContinuumOutput(const std::filesystem::path& out_dir, const SceneText& scene,
                                 double l0)
    : begin_(std::chrono::steady_clock::now()), dir_(out_dir) {
    prepare_output_directory(dir_);
    pending_.emplace(dir_ / "continuum.h5");
    file_ = h5::File::create(pending_->temporary().string());
    root_ = file_.root();
    parameters_ = root_.group("parameters");
    parameters_.write("scene", scene.as_written);
    parameters_.write("scene_effective", scene.effective);
    parameters_.attribute("kind", std::string("continuum"));
    parameters_.attribute("version", std::string(kVersion));
    parameters_.attribute("l0", l0);
}

void ContinuumOutput::put_series(const std::string& name, const std::vector<double>& value,
                                 const std::vector<double>& tau, const h5::Dims& dims,
                                 const std::string& description) {
    auto g = root_.group("observables/" + name);
    g.write("value", value, dims);
    g.write("tau", tau, {static_cast<std::uint64_t>(tau.size())});
    if (!description.empty()) g.attribute("description", description);
}

void ContinuumOutput::put_step_series(const StepSeries& s) {
    auto g = root_.group("observables/integrator");
    const h5::Dims dims{static_cast<std::uint64_t>(s.tau.size())};
    g.attribute("description",
                std::string("cumulative steps, right-hand sides and error-test failures at every "
                            "series point, and the step (in tau_H) tried next"));
    g.write("tau", s.tau, dims);
    g.write("steps", s.steps, dims);
    g.write("rhs_evaluations", s.rhs_evaluations, dims);
    g.write("rejected", s.rejected, dims);
    g.write("next_step", s.next_step, dims);
}

double ContinuumOutput::seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin_).count();
}

std::string ContinuumOutput::finish(const nlohmann::json& summary, const std::string& xdmf) {
    parameters_.write("summary", summary.dump(2));
    file_.close();
    pending_->commit();
    if (!xdmf.empty()) write_text_file(dir_ / "continuum.xdmf", xdmf);
    const std::string text = summary.dump(2) + "\n";
    write_text_file(dir_ / "summary.json", text);
    return text;
}

nlohmann::json loop_summary(const LoopResult& r, const Stepper& stepper, double tau, double seconds,
                            Method method) {
    if (r.failed_at_tau >= 0) tau = r.failed_at_tau;
    nlohmann::json j = {{"kind", "continuum"},
                        {"status", r.status},
                        {"tau", tau},
                        {"tau_H", r.tau_h},
                        {"steps", stepper.steps()},
                        {"rhs_evaluations", stepper.rhs_evaluations()},
                        {"error_test_failures", stepper.error_test_failures()},
                        {"krylov_iterations", stepper.krylov_iterations()},
                        {"wall_seconds", seconds},
                        {"integrator", to_string(method)}};
    if (!r.failure.empty()) j["error"] = r.failure;
    return j;
}

} // namespace granflow::continuum
