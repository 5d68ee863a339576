#pragma once
// Time integration of y' = f_E(t, y) + L y through SUNDIALS ARKODE (ARKStep): adaptive explicit
// Runge-Kutta (L absent) or additive ImEx Runge-Kutta with the linear part L implicit. L is
// diagonal in Fourier space, so the stage systems (I - gamma L) x = b are solved directly by a
// callback (a matrix-embedded linear solver: no Krylov iterations, no Jacobian). With
// newton_krylov the implicit part f_I(y) is nonlinear: Newton iterations with GMRES, the
// direct solve serving as preconditioner and Jacobian-vector products by difference quotients.
// src/continuum/time_integrator.cpp is the only file that includes SUNDIALS headers.

#include "granflow/parallel/communicator.hpp"

#include <cstddef>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace granflow::continuum {

// erk2 (Heun-Euler), erk3 (Bogacki-Shampine), erk4 (Zonneveld), erk5 (Dormand-Prince);
// imex3, imex4, imex5 (Kennedy-Carpenter ARK3(2)4L[2]SA, ARK4(3)6L[2]SA, ARK5(4)8L[2]SA);
// srk3, the fixed-step split scheme of fluctuating runs (stochastic_integrator.hpp, not
// ARKODE).
enum class Method { erk2, erk3, erk4, erk5, imex3, imex4, imex5, srk3 };

// The scene's name of a method and back; parse_method throws std::invalid_argument naming the
// known ones.
Method parse_method(const std::string& name);
std::string to_string(Method method);

struct IntegratorConfig {
    Method method = Method::erk5;
    double rtol = 1e-6;
    double atol = 1e-9;
    double fixed_step = 0.0;    // > 0: fixed steps of this size (no error control)
    long max_steps = 1'000'000; // per advance_to call
    double min_step = 0.0;      // steps below this are a failure ("collapsing step size")
    // ImEx with a nonlinear implicit part: Newton iterations with GMRES (SPGMR), the direct
    // solve of (I - gamma L) x = b as left preconditioner, refreshed at ARKODE's preconditioner
    // setups through `precondition` (given the state). False: the implicit part is linear and
    // the direct solve exact (one Newton iteration).
    bool newton_krylov = false;
};

// Nominal orders of the methods, and which have an implicit part.
int nominal_order(Method method);
bool is_imex(Method method);

struct IntegrationError : std::runtime_error {
    IntegrationError(const std::string& what, double at) : std::runtime_error(what), time(at) {}
    double time;
};

class TimeIntegrator {
  public:
    using Rhs = std::function<void(double t, const double* y, double* ydot)>;
    using LinearSolve = std::function<void(double gamma, const double* b, double* x)>;

    // n unknowns. For ImEx methods `implicit_part` computes L y and `solve` (I - gamma L) x = b.
    // A right-hand side may throw; the integrator then stops with that error.
    // On several ranks (comm), n is this rank's share of the unknowns and every call is
    // collective; advance_until's unknown is rank 0's.
    TimeIntegrator(std::size_t n, const IntegratorConfig& config, Rhs explicit_part,
                   Rhs implicit_part = {}, LinearSolve solve = {},
                   const parallel::Communicator& comm = parallel::Communicator::single(),
                   std::function<void(const double* y)> precondition = {});
    ~TimeIntegrator();
    TimeIntegrator(const TimeIntegrator&) = delete;
    TimeIntegrator& operator=(const TimeIntegrator&) = delete;

    // Starts afresh at (t0, y0), as a newly made integrator would: no step history, first step
    // h0 (0: ARKODE estimates it). The step and evaluation counts carry on across resets.
    void reset(double t0, const double* y0, double h0 = 0.0);
    // Counts done before this integrator existed (a run continued from a restart).
    void add_counts(long steps, long rhs_evaluations);
    // Called on the solution after every accepted step (a projection onto the invariants).
    void set_post_step(std::function<void(double t, double* y)> project);
    // Integrates to exactly t_out and writes y(t_out). Throws IntegrationError on failure.
    void advance_to(double t_out, double* y);
    // Integrates until unknown `index` reaches `value` (a root of y[index] - value, located by
    // ARKODE's root finder and interpolated to the root) or t_max, whichever is first; writes y
    // there and returns the time reached.
    double advance_until(std::size_t index, double value, double t_max, double* y);

    long steps() const;
    // Explicit plus implicit evaluations, with the implicit ones the Krylov solver's
    // Jacobian-vector products (difference quotients) take.
    long rhs_evaluations() const;
    long krylov_iterations() const; // GMRES iterations (Newton-Krylov only)
    // Steps rejected by the error test (since construction): an adaptive explicit method held
    // at its stability limit rejects many; one limited by accuracy, few.
    long error_test_failures() const;
    double last_step() const;
    double next_step() const; // the step size ARKODE will try next
    double current_time() const;

    struct Impl;

  private:
    std::unique_ptr<Impl> impl_;
};

} // namespace granflow::continuum
