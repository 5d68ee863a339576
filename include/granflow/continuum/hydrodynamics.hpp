#pragma once
// Nonlinear granular hydrodynamics (docs/physics.md section 4) in HCS-scaled variables (section 6),
// pseudo-spectrally on a periodic grid.
//
// Unknowns: a = ln(n/n0), u~ = u/v_H, b = ln(T/T_H), kept as Fourier coefficients, as functions
// of the HCS clock tau_H; lengths in units of l0 = v0/omega(n0, T0). Evolving ln n and ln T keeps
// density and temperature positive by construction. With zeta* = zeta/omega (= 2 gamma0) and
// rho = e^a, theta = e^b:
//
//   da/dtau  = -u.grad a - div u
//   du/dtau  = -u.grad u + (zeta*/2) u - (1/2) [div F + F.grad a],        F = Pi/rho
//   db/dtau  = -u.grad b + zeta* [1 - rho (chi/chi0) sqrt(theta)] - (2/d) p* div u
//              + (2/d) (eta~ S:S/2 + eta~_b (div u)^2)/(rho theta) + (2/d) [div G + G.grad(a + b)]
//   Pi = rho theta p* I - eta~ S - eta~_b I div u,  S = grad u + grad u^T - (2/d) I div u,
//   G = (kappa~ theta grad b + mu~ rho grad a)/(rho theta),
//   eta~ = eta(n,1) sqrt(theta) omega0/n0,  kappa~ = kappa(n,1) sqrt(theta)/(l0^2 n0 omega0),
//   mu~ = mu(n,1) theta^{3/2}/(l0^2 omega0)   (omega0 = omega(n0, 1)).
// With continuum.tc (the TC model) the cooling term rho (chi/chi0) sqrt(theta) and the
// dissipation carry the fraction exp(-2 t_c omega) of collisions that dissipate.
// Nonlinear terms are evaluated on the 3/2-padded grid (no quadratic aliasing) and the
// tendency is multiplied by the filter exp(-36 (k/k_max)^p). The collision clock,
// dtau/dtau_H = <rho (chi/chi0) sqrt(theta)>, and the dissipated energy are integrated
// alongside (the last two unknowns).
// The ImEx split puts the constant-coefficient diffusion (eta~0/2) lap u and (2/d) kappa~0 lap b
// in the implicit part; the rest (including its variable-coefficient remainder) is explicit.
// With variable_implicit the implicit part is the whole viscous stress and heat flux instead.

#include "granflow/continuum/local_terms.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/physics/gas_model.hpp"
#include "granflow/random.hpp"
#include "granflow/spectral/grid.hpp"

#include <complex>
#include <memory>
#include <string>
#include <vector>

namespace granflow::continuum {

struct HydroOptions {
    physics::GasModel model;
    double phi0 = 0.25;         // mean volume fraction
    double L = 100.0;           // box side in sigma
    int grid = 64;              // points per side
    double filter_order = 36.0; // p in exp(-36 (k/k_max)^p); 0 switches the filter off
    // TC model: collisions within tc mean free times (at the gas's current temperature) of a
    // partner's last one are elastic (local_terms.hpp); 0 switches it off.
    double tc = 0.0;
    // Shock viscosity coefficient c_q (local_terms.hpp); 0 switches it off.
    double shock_viscosity = 0.0;
    // Packed-phase pressure (local_terms.hpp): K (0: off), its onset phi_s and the close
    // packing phi_max (negative: random close packing and the crystalline close packing of d).
    double packing_pressure = 0.0;
    double packing_onset = -1.0, packing_limit = -1.0;
    // Knudsen limit of the transport c_K in grid cells (local_terms.hpp); 0 switches it off.
    double knudsen_limit = 0.0;
    // Book the spectral filter's energy in the balance (filter_energy below).
    bool book_filter = true;
    bool mu_term = true;
    bool viscous_heating = true;
    bool cooling = true;
    bool energy_equation = true;
    bool linearised = false; // integrate M(k) of the linear theory instead
    // The ImEx split (continuum.implicit): false puts the constant-coefficient diffusion of the
    // mean state in the implicit part (a direct solve by FFT); true the whole
    // variable-coefficient viscous stress and heat flux (a Newton-Krylov solve, preconditioned
    // by the constant-coefficient inverse at the state's largest diffusivities).
    bool variable_implicit = false;
    // Landau-Lifshitz fluctuating hydrodynamics: a random stress and heat flux with the
    // amplitudes of the local eta, eta_b, kappa and T (random_fluxes, a substep of its own).
    bool fluctuating = false;
    // The random stress's variance times the particles' measured noise ratio
    // physics::measured_stress_noise_ratio(alpha, phi) at each cell's phi (continuum.noise =
    // "granular"); false: the Landau-Lifshitz amplitudes as they are ("landau_lifshitz").
    bool granular_noise = false;
    // Fluctuating runs' deterministic step: the energy-keeping form at the grid's points
    // (conservative_rhs, true) or the pseudo-spectral one of deterministic runs (false), which
    // gains energy on grid-rough fields but runs further into clustered states
    // (continuum.fluctuating_rhs, docs/physics.md section 4).
    bool energy_keeping = true;
    int threads = 1;
    // FFTW times candidate algorithms when planning (FFTW_MEASURE): faster transforms, most of
    // all the MPI transposes (docs/parallel.md), but the plan, hence the round-off, may differ
    // from run to run, so restarts are no longer bitwise.
    bool fft_measure = false;
};

// What bounds an explicit step in a state (docs/tradeoff.md, step diagnosis): for each kind of
// term, 1/|lambda|_max of its largest eigenvalue on the grid, in tau_H. An integrator with
// stability boundary beta along the relevant axis is limited to beta times this time by that
// term alone. advective: k_max (sum_j |u~_j| + sqrt(d) c~) with c~ the local sound speed;
// diffusive: d k_max^2 nu over the explicitly treated part of the viscous and heat diffusion
// (with the ImEx split, its departure from the implicit constant coefficients); cooling:
// d(db/dtau)/db of the local cooling, zeta* rho (chi/chi0) sqrt(theta)/2; shock: d k_max^2
// times the shock viscosity's diffusivity (infinite when it is off).
struct StepLimits {
    double advective, diffusive, cooling, shock;
};

class Hydrodynamics {
  public:
    // On several ranks (comm) every field is this rank's slab (spectral/grid.hpp) and every
    // call is collective; the clock and the booked energies (the unknowns after the fields)
    // are rank 0's alone, so that the integrator's norms count them once.
    // right_hand_sides = false: a solver for the outputs of a distributed run's rank 0
    // (fields, means, step limits, restart states), without the padded grid and its scratch.
    explicit Hydrodynamics(const HydroOptions& options,
                           const parallel::Communicator& comm = parallel::Communicator::single(),
                           bool right_hand_sides = true);

    int dimension() const { return d_; }
    const HydroOptions& options() const { return o_; }
    const spectral::PeriodicGrid& grid() const { return *grid_; }
    double length_unit() const { return units_.l0; } // l0 in sigma
    double zeta_star() const { return units_.zeta_star; }
    std::size_t size() const { return n_unknowns_; } // real unknowns (for the integrator)
    const parallel::Communicator& communicator() const { return grid_->communicator(); }
    // Whether this rank holds the unknowns after the fields (rank 0), and their number.
    bool holds_scalars() const { return communicator().root(); }
    std::size_t scalar_count() const {
        return 2 + (packing_on() ? 1 : 0) + (books_filter() ? 1 : 0);
    }
    // The scalars' names in the state's order (restart frames keep them, so that a run of
    // other dynamics takes each one from its own slot).
    std::vector<std::string> scalar_names() const;
    // This rank's share of the field unknowns (the state before the scalars).
    std::size_t field_unknowns() const { return base_; }
    // The whole state in the one-rank layout (every field's modes of all ranks, then the
    // scalars) on rank 0 from the ranks' shares, and back (global read on rank 0 only). The
    // one-rank layout is that of restart frames, so a frame written on P ranks restarts on Q.
    std::vector<double> gather_state(const double* local) const;
    void scatter_state(const double* global, double* local) const;
    std::size_t global_size() const { return global_modes_ * field_count() * 2 + scalar_count(); }
    std::size_t field_count() const { return static_cast<std::size_t>(d_ + 2); }

    // Views of the state: field f (0 = a, 1..d = u, d+1 = b) as complex coefficients.
    std::complex<double>* field(double* state, std::size_t f) const;
    const std::complex<double>* field(const double* state, std::size_t f) const;
    double& collision_clock(double* state) const { return state[clock_index()]; }
    std::size_t clock_index() const { return base_; }
    // Energy dissipated per particle since tau_H = 0, in units of T_H (so that its equation is
    // autonomous too): dW/dtau_H = (d/2) zeta* <rho^2 theta^{3/2} chi/chi0> + zeta* W. The
    // balance E(tau_H) + W T_H = E(0) (docs/physics.md section 8) is the run's energy check.
    double& dissipated(double* state) const { return state[base_ + 1]; }
    // With the packed-phase pressure: the energy it holds, per particle in units of T_H,
    // dS/dtau_H = -<p_s div u~> + zeta* S, so that (E + W + S) T_H = E(0); 0 without it.
    double packing_store(const double* state) const {
        return packing_on() ? state[base_ + 2] : 0.0;
    }
    bool packing_on() const { return o_.packing_pressure > 0; }
    // The energy the spectral filter exp(-36 (k/k_max)^p) has taken from the fields (negative
    // where it added energy, as it does to the rough fields of a hand-over from particles:
    // the energy is not quadratic in the log variables), per particle in units of T_H:
    // dF/dtau_H = -P_f + zeta* F, with P_f the rate at which the
    // filtered part of the tendency changes the energy on the n-grid (the sum over the points
    // of dE/da a' + dE/du~ . u~' + dE/db b' for the tendency's removed part), so that
    // (E + W + S + F) T_H = E(0) holds to the integrator's tolerance and the aliasing of the
    // pseudo-spectral form. Booked by the pseudo-spectral right-hand side whenever a filter
    // acts (the energy-keeping form of fluctuating runs gives that energy to the heat instead).
    bool books_filter() const {
        return o_.book_filter && o_.filter_order > 0 && !o_.linearised && !conservative();
    }
    double filter_energy(const double* state) const {
        return books_filter() ? state[filter_index()] : 0.0;
    }
    std::size_t filter_index() const { return base_ + 2 + (packing_on() ? 1 : 0); }
    // The potential of the packed-phase pressure at its current strength, <psi(rho)> on the
    // n-grid in the units of packing_store: psi = rho int_{rho_s}^rho p_s(r)/r^2 dr, so that
    // d<psi>/dt = -<p_s div u~> wherever the continuity equation holds exactly. Beside the
    // booked work it shows what the discretisation does to it (docs/clustered_state.md).
    double packing_potential(const double* state) const;

    // Physical fields a, u, b on the n-grid from / to the state.
    void to_real(const double* state, std::size_t f, spectral::RealField& out) const;
    void from_real(const spectral::RealField& in, std::size_t f, double* state) const;

    // Right-hand sides: the whole tendency, its explicit and implicit (linear) parts, and the
    // direct solve of (I - gamma L) x = b.
    void rhs(const double* y, double* ydot) const;
    void explicit_rhs(const double* y, double* ydot) const;
    void implicit_rhs(const double* y, double* ydot) const;
    void solve_implicit(double gamma, const double* b, double* x) const;
    // The variable-coefficient split's preconditioner coefficients from a state.
    void precondition_at(const double* y) const;

    long rhs_evaluations() const { return evaluations_; }

    // The explicit step limits of a state (StepLimits); implicit_diffusion: the ImEx split's
    // constant-coefficient diffusion is implicit.
    StepLimits step_limits(const double* y, bool implicit_diffusion) const;

    // Fluctuating hydrodynamics (docs/physics.md section 4, Landau-Lifshitz form). In HCS-scaled
    // variables the noise amplitudes do not depend on T_H:
    //   <S~_ij S~_kl> = A_eta theta^{3/2} [eta (d_ik d_jl + d_il d_jk - (2/d) d_ij d_kl)
    //                    + eta_b d_ij d_kl] delta(r~) delta(tau_H),  A_eta = 2 omega0/(n0^2 l0^d)
    //   <X~_i X~_j> = A_kappa theta^{5/2} kappa d_ij delta delta,   A_kappa = 2/(n0^2 omega0
    //   l0^(d+2))
    // with eta, eta_b, kappa at (n, T = 1); S~ is added to the stress Pi/(n0 T_H), X~ to the heat
    // flux q/(n0 T_H omega_H l0).
    // The random stress and heat flux over dt (a substep of its own, hydrodynamics.cpp), with
    // the energy they move between flow and heat booked exactly on every path.
    void random_fluxes(double* y, double dt, Random& rng, int depth = 0) const;
    // The substeps random_fluxes added to keep each one's var(ln theta) small (noise_splits).
    long noise_splits() const { return noise_splits_; }
    // The uniform temperature factors c that random_fluxes applied to keep the total energy
    // (the second-order rest of its local exchange): sum of ln c and of |ln c|.
    double noise_energy_correction() const { return noise_correction_; }
    double noise_energy_correction_abs() const { return noise_correction_abs_; }
    // Fluctuating runs (conservative_rhs): the uniform rate of ln theta that gives the heat the
    // energy the last right-hand side's tendencies lost with the Nyquist modes the state does
    // not hold; the integrator books it with its stage weight (book_nyquist), and the sum is
    // the run's nyquist_energy_correction.
    void book_nyquist(double weight) const { nyquist_correction_ += weight * last_nyquist_rate_; }
    double nyquist_energy_correction() const { return nyquist_correction_; }

    // Invariants on the n-grid: mass <e^a> and scaled momentum <e^a u~> (which grows as
    // exp(zeta*/2 tau_H) because v_H decays while the physical momentum is constant).
    double mass(const double* state) const;
    std::vector<double> scaled_momentum(const double* state) const;
    // Projection after each step: a uniform shift of a and of u~ (the k = 0 modes only) that
    // restores mass and momentum exactly. Log variables keep n and T positive but make mass
    // and momentum nonlinear in the unknowns, which Runge-Kutta methods do not conserve; the
    // shift removes an error of the size of the local truncation error.
    void project(double* state, double mass_target,
                 const std::vector<double>& momentum_target) const;

  private:
    void nonlinear_rhs(const double* y, double* ydot) const;
    // Fluctuating runs: the energy-keeping form at the grid's points (conservative_rhs; they
    // have no shock viscosity).
    bool conservative() const {
        return o_.fluctuating && o_.energy_keeping && o_.shock_viscosity == 0.0;
    }
    void conservative_rhs(const double* y, double* ydot) const;
    void follow_mean_temperature(double ratio) const;
    void scalar_tendencies(const double* y, double* ydot, double clock, double loss, double packing,
                           double points) const;
    // P_f of filter_energy: the energy rate on the n-grid of the part of the tendency ydot
    // (before the filter) that the filter removes (collective; every rank gets the sum).
    double filter_power(const double* y, const double* ydot) const;
    double mean_temperature_ratio() const; // T_g/T_H from the padded fields
    // False when a density or temperature is not finite.
    template <int D>
    bool pointwise(std::size_t p0, std::size_t nb, std::size_t worker, double& clock, double& loss,
                   double& packing) const;
    static constexpr std::size_t kBlock = 512; // padded points per pass of the pointwise terms
    // Block arrays per worker: the kernel's, and the packed-phase pressure's work.
    static constexpr std::size_t kScratch = kLocalScratch + 1;
    spectral::RealField density(const double* state) const; // e^a on the n-grid
    std::vector<double> scaled_momentum(const double* state, const spectral::RealField& rho) const;
    void linear_rhs(const double* y, double* ydot) const;
    void rhs_part(const double* y, double* ydot, LocalConstants::Part part) const;
    mutable double precondition_u_ = 0.0, precondition_long_ = 0.0, precondition_b_ = 0.0;
    struct Diffusivities {
        double transverse, longitudinal, heat;
    };
    Diffusivities diffusivities(double rho, double sqrt_theta) const;
    double implicit_rate(std::size_t f, std::size_t s) const;

    HydroOptions o_;
    int d_;
    // Every rank's first spectral mode and number of modes (of one field), and their total.
    std::vector<std::size_t> rank_first_, rank_modes_;
    std::size_t global_modes_ = 0;
    std::unique_ptr<spectral::PeriodicGrid> grid_;
    std::size_t spec_, n_unknowns_;
    std::size_t base_;   // the first unknown after the fields: clock, dissipated (, stored)
    ReducedUnits units_; // n0, omega0, l0 and the coefficient scales (local_terms.hpp)
    // The linear theory's M(k) coefficients with this run's switches (linearised equations).
    LinearCoefficients linear_;
    double eta0_tilde_, kappa0_tilde_;
    std::vector<double> filter_;
    mutable long evaluations_ = 0;
    // Scratch: spectral work arrays and padded real fields.
    mutable spectral::SpectralField flux_hat_;
    mutable std::vector<spectral::RealField> grid_fields_; // filter_power's n-grid fields
    mutable std::vector<spectral::RealField> pad_;         // fields and gradients in, results out
    mutable spectral::RealField compression_;              // the shock viscosity's smoothed C
    std::vector<double> cell_smoothing_;                   // exp(-(k h)^2/2) times the filter
    void smoothed_compression() const;                     // compression_ from the padded gradients
    physics::GasModel::TransportConstants constants_;
    mutable LocalConstants local_;                   // tc_rate follows the state (the TC model)
    double a_eta_ = 0.0, a_kappa_ = 0.0;             // the noise amplitudes A_eta, A_kappa
    mutable std::vector<std::vector<double>> block_; // per-worker block scratch
    mutable std::vector<double> partial_;            // clock and loss per block
    // random_fluxes' corners: corner c sits at cell c + (1/2, ..., 1/2) h; corner_cells_[c 2^d
    // + o] is the cell c + o, o in {0, 1}^d (bit j of o: axis j), periodic.
    mutable std::vector<std::size_t> corner_cells_;
    // conservative_rhs's and random_fluxes' work arrays, kept between calls.
    mutable std::vector<spectral::RealField> scratch_, noise_scratch_;
    mutable std::vector<spectral::SpectralField> scratch_hat_;
    mutable double noise_correction_ = 0.0, noise_correction_abs_ = 0.0;
    mutable double last_nyquist_rate_ = 0.0, nyquist_correction_ = 0.0;
    mutable long noise_splits_ = 0;
    // One substep of random_fluxes, drawn unless its largest var(db) passes split_above (then
    // the state is left alone); returns that largest var(db).
    double random_substep(double* y, double dt, Random& rng, double split_above) const;
};

} // namespace granflow::continuum
