#include "granflow/continuum/time_integrator.hpp"

#include <arkode/arkode_arkstep.h>
#include <nvector/nvector_serial.h>
#ifdef GRANFLOW_HAVE_MPI
#include <mpi.h>
#include <nvector/nvector_parallel.h>
#endif
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sunlinsol/sunlinsol_spgmr.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>

namespace granflow::continuum {

namespace {

struct Tableau {
    int order;
    bool imex;
    ARKODE_ERKTableID erk;
    ARKODE_DIRKTableID dirk;
};

const Tableau& tableau(Method m) {
    static const Tableau erk2{2, false, ARKODE_HEUN_EULER_2_1_2, ARKODE_DIRK_NONE},
        erk3{3, false, ARKODE_BOGACKI_SHAMPINE_4_2_3, ARKODE_DIRK_NONE},
        erk4{4, false, ARKODE_ZONNEVELD_5_3_4, ARKODE_DIRK_NONE},
        erk5{5, false, ARKODE_DORMAND_PRINCE_7_4_5, ARKODE_DIRK_NONE},
        imex3{3, true, ARKODE_ARK324L2SA_ERK_4_2_3, ARKODE_ARK324L2SA_DIRK_4_2_3},
        imex4{4, true, ARKODE_ARK436L2SA_ERK_6_3_4, ARKODE_ARK436L2SA_DIRK_6_3_4},
        imex5{5, true, ARKODE_ARK548L2SA_ERK_8_4_5, ARKODE_ARK548L2SA_DIRK_8_4_5};
    switch (m) {
    case Method::erk2:
        return erk2;
    case Method::erk3:
        return erk3;
    case Method::erk4:
        return erk4;
    case Method::erk5:
        return erk5;
    case Method::imex3:
        return imex3;
    case Method::imex4:
        return imex4;
    case Method::imex5:
        return imex5;
    case Method::srk3:
        break;
    }
    throw std::invalid_argument("integrator srk3 is the stochastic RK3, not an ARKODE method");
}

constexpr std::pair<Method, const char*> kMethodNames[] = {
    {Method::erk2, "erk2"},   {Method::erk3, "erk3"},   {Method::erk4, "erk4"},
    {Method::erk5, "erk5"},   {Method::imex3, "imex3"}, {Method::imex4, "imex4"},
    {Method::imex5, "imex5"}, {Method::srk3, "srk3"}};

} // namespace

Method parse_method(const std::string& name) {
    for (const auto& [m, n] : kMethodNames)
        if (name == n) return m;
    throw std::invalid_argument("unknown integrator '" + name +
                                "' (known: erk2, erk3, erk4, erk5, imex3, imex4, imex5, srk3)");
}

std::string to_string(Method method) {
    for (const auto& [m, n] : kMethodNames)
        if (m == method) return n;
    return "?";
}

int nominal_order(Method method) {
    return method == Method::srk3 ? 3 : tableau(method).order;
}
bool is_imex(Method method) {
    return method != Method::srk3 && tableau(method).imex;
}

struct TimeIntegrator::Impl {
    std::size_t n;
    const parallel::Communicator* comm = nullptr;
    IntegratorConfig config;
    Rhs fe, fi;
    LinearSolve solve;
    std::function<void(const double*)> precondition;
    SUNContext ctx = nullptr;
    N_Vector y = nullptr;
    void* ark = nullptr;
    SUNLinearSolver ls = nullptr;
    std::exception_ptr error; // thrown inside a callback, rethrown after ARKStep returns
    std::function<void(double, double*)> project;
    std::size_t root_index = 0;
    double root_value = 0.0;
    long steps_before = 0, rhs_before = 0, failures_before = 0; // totals before the last reset
    long krylov_before = 0;

    static int post_step(realtype t, N_Vector y, void* data) {
        auto* self = static_cast<Impl*>(data);
        return guarded(self, [&] { self->project(t, N_VGetArrayPointer(y)); });
    }

    // On several ranks the watched unknown is rank 0's: every rank gets its value, so that
    // all locate the same root.
    static int root(realtype, N_Vector y, realtype* g, void* data) {
        auto* self = static_cast<Impl*>(data);
        const double v = self->comm->root() ? N_VGetArrayPointer(y)[self->root_index] : 0.0;
        g[0] = self->comm->broadcast(v) - self->root_value;
        return 0;
    }

    // A callback's exception is kept and rethrown once ARKStep has returned.
    template <class F>
    static int guarded(Impl* self, F&& f) {
        try {
            f();
            return 0;
        } catch (...) {
            self->error = std::current_exception();
            return -1; // unrecoverable
        }
    }
    static int explicit_rhs(realtype t, N_Vector y, N_Vector ydot, void* data) {
        auto* self = static_cast<Impl*>(data);
        return guarded(self, [&] { self->fe(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot)); });
    }
    static int implicit_rhs(realtype t, N_Vector y, N_Vector ydot, void* data) {
        auto* self = static_cast<Impl*>(data);
        return guarded(self, [&] { self->fi(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot)); });
    }

    // Matrix-embedded linear solver: (I - gamma L) x = b with gamma from ARKStep.
    static SUNLinearSolver_Type ls_type(SUNLinearSolver) { return SUNLINEARSOLVER_MATRIX_EMBEDDED; }
    static int ls_setup(SUNLinearSolver, SUNMatrix) { return 0; }
    static int ls_solve(SUNLinearSolver S, SUNMatrix, N_Vector x, N_Vector b, realtype) {
        auto* self = static_cast<Impl*>(S->content);
        realtype gamma = 0;
        if (ARKStepGetCurrentGamma(self->ark, &gamma) != ARK_SUCCESS) return -1;
        self->solve(gamma, N_VGetArrayPointer(b), N_VGetArrayPointer(x));
        return 0;
    }
    // Newton-Krylov: the direct solve as left preconditioner, P z = r with P = I - gamma L.
    static int prec_setup(realtype, N_Vector y, N_Vector, booleantype jok, booleantype* jcur,
                          realtype, void* data) {
        auto* self = static_cast<Impl*>(data);
        *jcur = SUNTRUE;
        if (jok) return 0;
        return guarded(self, [&] { self->precondition(N_VGetArrayPointer(y)); });
    }
    static int prec_solve(realtype, N_Vector, N_Vector, N_Vector r, N_Vector z, realtype gamma,
                          realtype, int, void* data) {
        auto* self = static_cast<Impl*>(data);
        return guarded(self,
                       [&] { self->solve(gamma, N_VGetArrayPointer(r), N_VGetArrayPointer(z)); });
    }
    static int ls_free(SUNLinearSolver S) {
        if (S) {
            S->content = nullptr;
            SUNLinSolFreeEmpty(S);
        }
        return 0;
    }
};

TimeIntegrator::TimeIntegrator(std::size_t n, const IntegratorConfig& config, Rhs explicit_part,
                               Rhs implicit_part, LinearSolve solve,
                               const parallel::Communicator& comm,
                               std::function<void(const double*)> precondition)
    : impl_(std::make_unique<Impl>()) {
    auto& s = *impl_;
    const Tableau& m = tableau(config.method);
    if (m.imex && (!implicit_part || !solve))
        throw std::invalid_argument("integrator " + to_string(config.method) +
                                    " needs an implicit part");
    if (!(config.rtol > 0 && config.atol > 0) && config.fixed_step <= 0)
        throw std::invalid_argument("tolerances must be positive");
    s.n = n;
    s.comm = &comm;
    s.config = config;
    s.fe = std::move(explicit_part);
    s.fi = std::move(implicit_part);
    s.solve = std::move(solve);
    s.precondition = std::move(precondition);
    if (config.newton_krylov && (!m.imex || !s.precondition))
        throw std::invalid_argument("Newton-Krylov needs an ImEx method and a preconditioner");
    if (SUNContext_Create(nullptr, &s.ctx) != 0)
        throw std::runtime_error("SUNContext_Create failed");
    if (comm.distributed()) {
#ifdef GRANFLOW_HAVE_MPI
        // The unknowns of all ranks are one vector: norms and error tests are global.
        const auto global = static_cast<sunindextype>(comm.sum(static_cast<double>(n)));
        s.y = N_VNew_Parallel(*static_cast<const MPI_Comm*>(comm.native_handle()),
                              static_cast<sunindextype>(n), global, s.ctx);
#endif
    } else {
        s.y = N_VNew_Serial(static_cast<sunindextype>(n), s.ctx);
    }
    if (!s.y) throw std::runtime_error("N_Vector could not be made");
    N_VConst(0.0, s.y);
    s.ark =
        ARKStepCreate(Impl::explicit_rhs, m.imex ? Impl::implicit_rhs : nullptr, 0.0, s.y, s.ctx);
    if (!s.ark) throw std::runtime_error("ARKStepCreate failed");
    ARKStepSetUserData(s.ark, &s);
    // ARKODE's own messages would print on stderr beside ours (a signal, for one, ends the
    // integration through the post-step hook): every failure is reported by the caller.
    ARKStepSetErrHandlerFn(
        s.ark, [](int, const char*, const char*, char*, void*) {}, nullptr);
    if (m.imex && config.newton_krylov) {
        ARKStepSetTableNum(s.ark, m.dirk, m.erk);
        s.ls = SUNLinSol_SPGMR(s.y, SUN_PREC_LEFT, 20, s.ctx);
        if (!s.ls) throw std::runtime_error("SUNLinSol_SPGMR failed");
        if (ARKStepSetLinearSolver(s.ark, s.ls, nullptr) != ARKLS_SUCCESS)
            throw std::runtime_error("ARKStepSetLinearSolver failed");
        if (ARKStepSetPreconditioner(s.ark, Impl::prec_setup, Impl::prec_solve) != ARKLS_SUCCESS)
            throw std::runtime_error("ARKStepSetPreconditioner failed");
        // Newton's first guess from the last step's interpolant (the maximum-order predictor):
        // half the Newton and Krylov iterations of the trivial guess (small.toml to tau = 30:
        // 7828 against 15191 right-hand sides, the same fields).
        ARKStepSetPredictorMethod(s.ark, 1);
    } else if (m.imex) {
        ARKStepSetTableNum(s.ark, m.dirk, m.erk);
        s.ls = SUNLinSolNewEmpty(s.ctx);
        s.ls->content = &s;
        s.ls->ops->gettype = Impl::ls_type;
        s.ls->ops->setup = Impl::ls_setup;
        s.ls->ops->solve = Impl::ls_solve;
        s.ls->ops->free = Impl::ls_free;
        if (ARKStepSetLinearSolver(s.ark, s.ls, nullptr) != ARKLS_SUCCESS)
            throw std::runtime_error("ARKStepSetLinearSolver failed");
        ARKStepSetLinear(s.ark, 0); // L is linear and constant: one Newton iteration is exact
    } else {
        ARKStepSetTableNum(s.ark, ARKODE_DIRK_NONE, m.erk);
    }
    ARKStepSStolerances(s.ark, config.rtol, config.atol);
    if (config.fixed_step > 0) ARKStepSetFixedStep(s.ark, config.fixed_step);
    ARKStepSetMaxNumSteps(s.ark, config.max_steps);
    if (config.min_step > 0) ARKStepSetMinStep(s.ark, config.min_step);
}

TimeIntegrator::~TimeIntegrator() {
    auto& s = *impl_;
    if (s.ark) ARKStepFree(&s.ark);
    if (s.ls) SUNLinSolFree(s.ls);
    if (s.y) N_VDestroy(s.y);
    if (s.ctx) SUNContext_Free(&s.ctx);
}

void TimeIntegrator::reset(double t0, const double* y0, double h0) {
    auto& s = *impl_;
    // ReInit zeroes ARKODE's counters: keep the totals.
    const long steps_so_far = steps(), rhs_so_far = rhs_evaluations();
    s.failures_before = error_test_failures();
    s.krylov_before = krylov_iterations();
    s.steps_before = steps_so_far;
    s.rhs_before = rhs_so_far;
    double* y = N_VGetArrayPointer(s.y);
    for (std::size_t i = 0; i < s.n; ++i) y[i] = y0[i];
    const Tableau& m = tableau(s.config.method);
    ARKStepReInit(s.ark, Impl::explicit_rhs, m.imex ? Impl::implicit_rhs : nullptr, t0, s.y);
    if (s.config.fixed_step <= 0) ARKStepSetInitStep(s.ark, h0);
}

void TimeIntegrator::add_counts(long steps, long rhs_evaluations) {
    impl_->steps_before += steps;
    impl_->rhs_before += rhs_evaluations;
}

namespace {
// One ARKStepEvolve call to t_out with the adapter's error handling: an exception from a
// callback is rethrown as it was; a failed step becomes IntegrationError with the reason.
double evolve(TimeIntegrator::Impl& s, double t_out, double* y_out) {
    realtype t = 0;
    ARKStepSetStopTime(s.ark, t_out);
    const int flag = ARKStepEvolve(s.ark, t_out, s.y, &t, ARK_NORMAL);
    if (s.error) {
        auto e = s.error;
        s.error = nullptr;
        std::rethrow_exception(e);
    }
    if (flag < 0) {
        // ARKODE allocates the name; the caller frees it.
        char* name = ARKStepGetReturnFlagName(flag);
        std::string why = name ? name : "unknown flag";
        std::free(name);
        if (flag == ARK_TOO_MUCH_WORK) {
            // Not a failed step: the steps shrank until one output interval needed more than
            // the budget (a slow collapse, or an interval too long for the flow).
            realtype h = 0;
            ARKStepGetCurrentStep(s.ark, &h);
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          " (more than %ld steps before the next output time; the step size "
                          "had fallen to %.3g)",
                          s.config.max_steps, static_cast<double>(h));
            why += buf;
        }
        if (flag == ARK_ERR_FAILURE || flag == ARK_CONV_FAILURE) why += " (step size collapsed)";
        throw IntegrationError("time integration failed: " + why, t);
    }
    const double* y = N_VGetArrayPointer(s.y);
    for (std::size_t i = 0; i < s.n; ++i) y_out[i] = y[i];
    return t;
}
} // namespace

void TimeIntegrator::advance_to(double t_out, double* y_out) {
    evolve(*impl_, t_out, y_out);
}

void TimeIntegrator::set_post_step(std::function<void(double t, double* y)> project) {
    impl_->project = std::move(project);
    ARKStepSetPostprocessStepFn(impl_->ark, impl_->project ? Impl::post_step : nullptr);
}

double TimeIntegrator::advance_until(std::size_t index, double value, double t_max, double* y_out) {
    auto& s = *impl_;
    s.root_index = index;
    s.root_value = value;
    ARKStepRootInit(s.ark, 1, Impl::root);
    struct Off {
        void* ark;
        ~Off() { ARKStepRootInit(ark, 0, nullptr); }
    } off{s.ark};
    return evolve(s, t_max, y_out);
}

long TimeIntegrator::steps() const {
    long n = 0;
    ARKStepGetNumSteps(impl_->ark, &n);
    return impl_->steps_before + n;
}

long TimeIntegrator::rhs_evaluations() const {
    long fe = 0, fi = 0, jv = 0;
    ARKStepGetNumRhsEvals(impl_->ark, &fe, &fi);
    if (impl_->config.newton_krylov) ARKStepGetNumLinRhsEvals(impl_->ark, &jv);
    return impl_->rhs_before + fe + fi + jv;
}

long TimeIntegrator::krylov_iterations() const {
    long n = 0;
    if (impl_->config.newton_krylov) ARKStepGetNumLinIters(impl_->ark, &n);
    return impl_->krylov_before + n;
}

long TimeIntegrator::error_test_failures() const {
    long n = 0;
    ARKStepGetNumErrTestFails(impl_->ark, &n);
    return impl_->failures_before + n;
}

double TimeIntegrator::next_step() const {
    realtype h = 0;
    ARKStepGetCurrentStep(impl_->ark, &h);
    return h;
}

double TimeIntegrator::last_step() const {
    realtype h = 0;
    ARKStepGetLastStep(impl_->ark, &h);
    return h;
}

double TimeIntegrator::current_time() const {
    realtype t = 0;
    ARKStepGetCurrentTime(impl_->ark, &t);
    return t;
}

} // namespace granflow::continuum
