#pragma once
// The one run loop of every continuum run, periodic or between walls: the output schedule
// (series every series_dtau, frames at fields_tau, both on the collision clock), the
// energy-balance stop, SIGINT/SIGTERM, integration failures and the progress line. What
// advances the state is a Stepper (ARKODE's ERK or ImEx, or the stochastic RK3 of fluctuating
// runs); what the state means and how it is written is the driver's (continuum_run.cpp,
// wall_run.cpp), behind RunDriver. ContinuumOutput is the file both write: continuum.h5
// under a temporary name, then summary, rename, XDMF and summary.json.

#include "granflow/continuum/config.hpp"
#include "granflow/continuum/time_integrator.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/output.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace granflow::continuum {

class Hydrodynamics;
class StochasticRk3;

// Advances a state owned by the caller on the HCS clock tau_H.
class Stepper {
  public:
    virtual ~Stepper() = default;
    // Advances until the collision clock reaches `target` (or tau_H reaches t_max, a clock
    // that has stopped); returns tau_H there. Throws on failure; throws Interruption when a
    // signal arrived.
    virtual double advance(double target, double tau_h, double t_max) = 0;
    // Starts afresh at tau_H with first step h (fresh step history), as a run continued from
    // a restart frame written here would.
    virtual void restart(double tau_h, double h) = 0;
    // The first step such a continued run takes: the one passed to the last restart while no
    // step has been taken since, else the step ARKODE would try next.
    virtual double restart_step() const = 0;
    virtual double next_step() const = 0;
    virtual long steps() const = 0;
    virtual long rhs_evaluations() const = 0;
    // Steps rejected by the error test in this process (0 for fixed steps).
    virtual long error_test_failures() const { return 0; }
    // Newton-Krylov (continuum.implicit = "variable"): GMRES iterations in this process.
    virtual long krylov_iterations() const { return 0; }
};

// Thrown from a stepper when SIGINT/SIGTERM arrived (after the step it arrived in).
struct Interruption : std::exception {
    const char* what() const noexcept override { return "interrupted"; }
};

// ARKODE's ERK (rhs alone) or ImEx (explicit, implicit and the stage solve of
// (I - gamma L) x = b), projecting the state onto its invariants after every step and at the
// root where the clock reaches its target.
struct SplitRhs {
    TimeIntegrator::Rhs explicit_part, implicit_part;
    TimeIntegrator::LinearSolve solve;
    std::function<void(const double* y)> precondition; // Newton-Krylov only
};
class ArkodeStepper final : public Stepper {
  public:
    using Projection = std::function<void(double tau_h, double* y)>;
    // On several ranks (comm) state is this rank's share and clock_index rank 0's.
    ArkodeStepper(std::size_t n, const IntegratorConfig& config, SplitRhs rhs, double* state,
                  std::size_t clock_index, Projection project,
                  const parallel::Communicator& comm = parallel::Communicator::single());
    double advance(double target, double tau_h, double t_max) override;
    void restart(double tau_h, double h) override;
    double restart_step() const override;
    double next_step() const override { return integ_.next_step(); }
    long steps() const override { return integ_.steps(); }
    long rhs_evaluations() const override { return integ_.rhs_evaluations(); }
    long error_test_failures() const override { return integ_.error_test_failures(); }
    long krylov_iterations() const override { return integ_.krylov_iterations(); }
    // Counts done before (a run continued from a restart frame); they count as taken before
    // the last restart.
    void add_counts(long steps, long rhs) {
        integ_.add_counts(steps, rhs);
        reset_steps_ = integ_.steps();
    }

  private:
    TimeIntegrator integ_;
    const parallel::Communicator& comm_;
    double* y_;
    std::size_t clock_;
    Projection project_;
    double reset_h_ = 0.0;
    long reset_steps_ = 0;
};

// Fixed steps of the stochastic RK3 until the clock passes the target (no root finding: the
// frame and series points fall within one step after their tau).
class StochasticStepper final : public Stepper {
  public:
    using Projection = std::function<void(double tau_h, double* y)>;
    StochasticStepper(const Hydrodynamics& hydro, double dt, std::uint64_t seed, double* state,
                      Projection project);
    ~StochasticStepper() override;
    double advance(double target, double tau_h, double t_max) override;
    void restart(double, double) override {}
    double restart_step() const override;
    double next_step() const override { return restart_step(); }
    long steps() const override;
    long rhs_evaluations() const override;

  private:
    const Hydrodynamics& hydro_;
    std::unique_ptr<StochasticRk3> srk_;
    double* y_;
    Projection project_;
};

// A series point's energy check: the balance's relative residual (with everything the run
// books) and the share of E(0) the spectral filter has taken (negative: added; booked in the
// balance, 0 where nothing is filtered). Either beyond continuum.max_energy_error stops the run.
struct EnergyCheck {
    double residual = 0.0;
    double filter = 0.0;
};

// What the loop asks of a driver.
class RunDriver {
  public:
    virtual ~RunDriver() = default;
    virtual double collision_clock() const = 0;
    // Appends a series point; returns the energy check (EnergyCheck) against
    // continuum.max_energy_error, or nothing where it is not checked.
    virtual std::optional<EnergyCheck> record_series(double tau_h) = 0;
    // Writes a frame; h_next is the first step a run continued from it takes.
    virtual void write_frame(double tau_h, double h_next, long steps, long rhs) = 0;
    // Periodic runs restart the stepper at every frame so that a run continued from it
    // repeats the same steps (bitwise the same outputs).
    virtual bool restarts_at_frames() const = 0;
    // Called at every output point after the frames, before the next advance (the wall
    // solver renews its implicit coefficients there).
    virtual void at_output_point(Stepper&, double /*tau_h*/) {}
    // The densest, coldest and fastest points of the last good state (diagnosis.hpp).
    virtual std::string last_good_state() const = 0;
};

// What the integrator had done at every series point (cumulative counts, and the step it
// would try next): the steps-per-tau figures of each phase of a run (docs/tradeoff.md).
struct StepSeries {
    std::vector<double> tau, steps, rhs_evaluations, rejected, next_step;
};

struct LoopResult {
    std::string status = "tau_end reached"; // or "failed", "interrupted by a signal"
    std::string failure;                    // the one-line message of a failed run
    double tau_h = 0.0;
    // The collision clock of the last good state of a run that failed (its state may not be
    // finite any more); negative otherwise.
    double failed_at_tau = -1.0;
    StepSeries steps;
};

struct LoopSettings {
    const RunSettings* run;
    bool check_energy = true; // stop when the balance is broken by more than allowed
    std::string label = "continuum";
    bool progress = true;
    // What a broken energy balance means, for the stop message.
    std::string unbalanced = "the fields are not resolved on this grid (refine it, or smooth the "
                             "initial fields)";
    // Added to the message of a run that stops on an error (what the run's settings say of it).
    std::string hint = "";
    // The ranks that run the loop together: a signal on any of them stops all after the same
    // step; only rank 0 shows progress.
    const parallel::Communicator* comm = &parallel::Communicator::single();
};

// Whether a signal arrived on any rank (collective).
bool interrupted_on_any(const parallel::Communicator& comm);

// Runs from tau_h to run.tau_end (collision clock).
LoopResult run_loop(RunDriver& driver, Stepper& stepper, double tau_h, const LoopSettings& s);

// continuum.h5 under its temporary name, with the parameters every continuum output has
// (scene as written and effective, kind, version, l0), series and summary.
class ContinuumOutput {
  public:
    ContinuumOutput(const std::filesystem::path& out_dir, const SceneText& scene, double l0);
    h5::Group& root() { return root_; }
    h5::Group& parameters() { return parameters_; }
    // observables/<name>/{value, tau} (and a description attribute if one is given).
    void put_series(const std::string& name, const std::vector<double>& value,
                    const std::vector<double>& tau, const h5::Dims& dims,
                    const std::string& description = "");
    // The summary into parameters/summary, the file closed and renamed into place (on
    // failure too: the frames written so far are complete and stay), then continuum.xdmf (the
    // XDMF text that refers to it; none when empty) and summary.json. Returns the summary text.
    std::string finish(const nlohmann::json& summary, const std::string& xdmf);
    // observables/integrator/{steps, rhs_evaluations, rejected, next_step} against tau.
    void put_step_series(const StepSeries& s);
    const std::filesystem::path& directory() const { return dir_; }
    double seconds() const;

  private:
    std::chrono::steady_clock::time_point begin_;
    std::filesystem::path dir_;
    std::optional<PendingFile> pending_;
    h5::File file_;
    h5::Group root_, parameters_;
};

// The summary figures every continuum run reports.
nlohmann::json loop_summary(const LoopResult& r, const Stepper& stepper, double tau, double seconds,
                            Method method);

} // namespace granflow::continuum
