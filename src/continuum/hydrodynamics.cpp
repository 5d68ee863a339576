#include "granflow/continuum/hydrodynamics.hpp"

#include "granflow/continuum/local_terms.hpp"
#include "granflow/physics/kinetic_theory.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

namespace granflow::continuum {

using Complex = std::complex<double>;

Hydrodynamics::Hydrodynamics(const HydroOptions& options, const parallel::Communicator& comm,
                             bool right_hand_sides)
    : o_(options), d_(options.model.d) {
    if (comm.distributed() && o_.fluctuating)
        throw std::invalid_argument("fluctuating hydrodynamics runs on one rank only");
    if (d_ != 2 && d_ != 3) throw std::invalid_argument("dimension must be 2 or 3");
    const auto& m = o_.model;
    units_ = reduced_units(m, o_.phi0, o_.cooling);
    const auto tc = m.transport(units_.n0, 1.0);
    eta0_tilde_ = tc.eta * units_.eta_scale;
    kappa0_tilde_ = tc.kappa * units_.kappa_scale;
    grid_ = std::make_unique<spectral::PeriodicGrid>(d_, o_.grid, o_.L / units_.l0, o_.threads,
                                                     o_.fft_measure && right_hand_sides, comm,
                                                     right_hand_sides);
    if (o_.fluctuating) grid_->use_compact_derivatives(); // random_fluxes' difference
    spec_ = grid_->spectral_size();
    base_ = field_count() * spec_ * 2;
    n_unknowns_ = base_ + (comm.root() ? scalar_count() : 0);
    {
        const auto P = static_cast<std::size_t>(comm.size()),
                   r = static_cast<std::size_t>(comm.rank());
        std::vector<double> modes(P, 0.0);
        modes[r] = static_cast<double>(spec_);
        comm.sum(modes.data(), P);
        std::size_t first = 0;
        for (std::size_t q = 0; q < P; ++q) {
            rank_first_.push_back(first);
            rank_modes_.push_back(static_cast<std::size_t>(modes[q]));
            first += rank_modes_.back();
        }
        global_modes_ = first;
    }
    filter_.assign(spec_, 1.0);
    if (o_.filter_order > 0) {
        const double kmax = grid_->k_max();
        for (std::size_t s = 0; s < spec_; ++s)
            filter_[s] =
                std::exp(-36.0 * std::pow(std::sqrt(grid_->k_squared(s)) / kmax, o_.filter_order));
    }
    constants_ = m.transport_constants();
    a_eta_ = 2.0 * units_.omega0 / (units_.n0 * units_.n0 * std::pow(units_.l0, d_));
    a_kappa_ = 2.0 / (units_.n0 * units_.n0 * units_.omega0 * std::pow(units_.l0, d_ + 2));
    local_ = local_constants(o_, units_, 1.0);
    if (o_.packing_pressure > 0) {
        const double onset =
            o_.packing_onset >= 0 ? o_.packing_onset : physics::torquato_close_packing(d_);
        const double limit =
            o_.packing_limit >= 0 ? o_.packing_limit : physics::crystalline_close_packing(d_);
        if (!(onset < limit))
            throw std::invalid_argument("packing onset must lie below the packing limit");
        local_.packing_onset = onset;
        local_.packing_span = limit - onset;
    }
    {
        const double h = grid_->side() / o_.grid; // grid spacing in l0
        local_.shock_q = 2.0 * o_.shock_viscosity * h * h;
        local_.knudsen_length = o_.knudsen_limit * h;
    }
    if (o_.linearised) {
        linear_ = linear_coefficients(m, o_.phi0);
        linear_.zeta_star = units_.zeta_star; // the cooling switch
        if (!o_.mu_term) linear_.mu_term = 0.0;
    }
    if (!right_hand_sides) return; // outputs only: no padded scratch
    block_.assign(kScratch * static_cast<std::size_t>(std::max(1, o_.threads)),
                  std::vector<double>(kBlock));
    const std::size_t nfields = field_count();
    flux_hat_ = grid_->spectral_field();
    pad_.assign(nfields * (1 + d_), spectral::RealField(grid_->padded_fft().real_size()));
    if (local_.shock_q > 0) {
        compression_ = spectral::RealField(grid_->padded_fft().real_size());
        const double h = grid_->spacing();
        cell_smoothing_.resize(spec_);
        for (std::size_t s = 0; s < spec_; ++s)
            cell_smoothing_[s] = std::exp(-0.5 * grid_->k_squared(s) * h * h) * filter_[s];
    }
}

Complex* Hydrodynamics::field(double* state, std::size_t f) const {
    return reinterpret_cast<Complex*>(state) + f * spec_;
}
const Complex* Hydrodynamics::field(const double* state, std::size_t f) const {
    return reinterpret_cast<const Complex*>(state) + f * spec_;
}

void Hydrodynamics::to_real(const double* state, std::size_t f, spectral::RealField& out) const {
    spectral::SpectralField s(field(state, f), field(state, f) + spec_);
    grid_->fft().backward(s, out);
}

void Hydrodynamics::from_real(const spectral::RealField& in, std::size_t f, double* state) const {
    spectral::SpectralField s;
    grid_->fft().forward(in, s);
    Complex* dst = field(state, f);
    for (std::size_t i = 0; i < spec_; ++i) dst[i] = grid_->nyquist(i) ? Complex(0.0) : s[i];
}

spectral::RealField Hydrodynamics::density(const double* state) const {
    spectral::RealField rho;
    to_real(state, 0, rho);
    for (double& x : rho) x = std::exp(x);
    return rho;
}

double Hydrodynamics::mass(const double* state) const {
    const auto rho = density(state);
    double m = 0.0;
    for (double x : rho) m += x;
    return communicator().sum(m) / static_cast<double>(grid_->global_real_size());
}

std::vector<double> Hydrodynamics::scaled_momentum(const double* state) const {
    return scaled_momentum(state, density(state));
}

std::vector<double> Hydrodynamics::scaled_momentum(const double* state,
                                                   const spectral::RealField& rho) const {
    spectral::RealField u;
    std::vector<double> p(static_cast<std::size_t>(d_), 0.0);
    for (int i = 0; i < d_; ++i) {
        to_real(state, static_cast<std::size_t>(1 + i), u);
        double s = 0.0;
        for (std::size_t k = 0; k < rho.size(); ++k) s += rho[k] * u[k];
        p[static_cast<std::size_t>(i)] = s;
    }
    communicator().sum(p.data(), p.size());
    for (double& x : p) x /= static_cast<double>(grid_->global_real_size());
    return p;
}

void Hydrodynamics::project(double* state, double mass_target,
                            const std::vector<double>& momentum_target) const {
    // The k = 0 coefficient is the sum over the n^d points (FFTW's convention).
    const double points = static_cast<double>(grid_->global_real_size());
    const auto rho = density(state);
    double m = 0.0;
    for (double x : rho) m += x;
    m = communicator().sum(m) / points;
    // Shifting a by ln(s) multiplies the density, hence the momentum, by s.
    const double s = mass_target / m;
    const bool mean = grid_->holds_mean_mode();
    if (mean) field(state, 0)[0] += points * std::log(s);
    const auto p = scaled_momentum(state, rho);
    for (int i = 0; i < d_ && mean; ++i)
        field(state, static_cast<std::size_t>(1 + i))[0] +=
            points *
            (momentum_target[static_cast<std::size_t>(i)] - s * p[static_cast<std::size_t>(i)]) /
            mass_target;
}

std::vector<std::string> Hydrodynamics::scalar_names() const {
    std::vector<std::string> names = {"collision_clock", "dissipated"};
    if (packing_on()) names.push_back("packing_store");
    if (books_filter()) names.push_back("filter_energy");
    return names;
}

std::vector<double> Hydrodynamics::gather_state(const double* local) const {
    const auto& comm = communicator();
    const std::size_t nf = field_count(), P = rank_modes_.size();
    if (!comm.distributed()) return {local, local + n_unknowns_};
    std::vector<int> counts(P);
    std::size_t total = 0;
    for (std::size_t q = 0; q < P; ++q) {
        counts[q] = static_cast<int>(2 * nf * rank_modes_[q] + (q == 0 ? scalar_count() : 0));
        total += static_cast<std::size_t>(counts[q]);
    }
    std::vector<double> all(comm.root() ? total : 0);
    comm.gather(local, counts, all.data());
    if (!comm.root()) return {};
    // Rank by rank [field 0's slab, field 1's slab, ...(, scalars)] -> field by field.
    std::vector<double> global(global_size());
    const double* src = all.data();
    for (std::size_t q = 0; q < P; ++q) {
        for (std::size_t f = 0; f < nf; ++f) {
            std::copy_n(src, 2 * rank_modes_[q],
                        global.data() + 2 * (f * global_modes_ + rank_first_[q]));
            src += 2 * rank_modes_[q];
        }
        if (q == 0) {
            std::copy_n(src, scalar_count(), global.data() + 2 * nf * global_modes_);
            src += scalar_count();
        }
    }
    return global;
}

void Hydrodynamics::scatter_state(const double* global, double* local) const {
    const auto& comm = communicator();
    const std::size_t nf = field_count(), P = rank_modes_.size();
    if (!comm.distributed()) {
        std::copy_n(global, n_unknowns_, local);
        return;
    }
    std::vector<int> counts(P);
    std::vector<double> all;
    for (std::size_t q = 0; q < P; ++q)
        counts[q] = static_cast<int>(2 * nf * rank_modes_[q] + (q == 0 ? scalar_count() : 0));
    if (comm.root()) {
        for (std::size_t q = 0; q < P; ++q) {
            for (std::size_t f = 0; f < nf; ++f) {
                const double* src = global + 2 * (f * global_modes_ + rank_first_[q]);
                all.insert(all.end(), src, src + 2 * rank_modes_[q]);
            }
            if (q == 0) {
                const double* src = global + 2 * nf * global_modes_;
                all.insert(all.end(), src, src + scalar_count());
            }
        }
    }
    comm.scatter(all.data(), counts, local);
}

void Hydrodynamics::rhs(const double* y, double* ydot) const {
    if (pad_.empty()) throw std::logic_error("Hydrodynamics made for outputs only");
    ++evaluations_;
    if (o_.linearised)
        linear_rhs(y, ydot);
    else if (conservative())
        conservative_rhs(y, ydot);
    else
        nonlinear_rhs(y, ydot);
}

// Rate of the implicit part for field f at mode s: L = -(eta~0/2) k^2 on u, -(2/d) kappa~0 k^2 on
// b; with the variable-coefficient split the preconditioner's -nu k^2 (precondition_at).
double Hydrodynamics::implicit_rate(std::size_t f, std::size_t s) const {
    const double k2 = grid_->k_squared(s);
    const bool variable = o_.variable_implicit;
    if (f >= 1 && f <= static_cast<std::size_t>(d_))
        return -(variable ? precondition_u_ : 0.5 * eta0_tilde_) * k2;
    if (f == static_cast<std::size_t>(d_ + 1) && o_.energy_equation)
        return -(variable ? precondition_b_ : (2.0 / d_) * kappa0_tilde_) * k2;
    return 0.0;
}

// One part of the nonlinear tendency (the variable-coefficient ImEx split).
void Hydrodynamics::rhs_part(const double* y, double* ydot, LocalConstants::Part part) const {
    local_.part = part;
    struct Reset {
        LocalConstants& k;
        ~Reset() { k.part = LocalConstants::Part::all; }
    } reset{local_};
    rhs(y, ydot);
}

void Hydrodynamics::implicit_rhs(const double* y, double* ydot) const {
    if (o_.variable_implicit) {
        rhs_part(y, ydot, LocalConstants::Part::diffusion);
        return;
    }
    for (std::size_t f = 0; f < field_count(); ++f) {
        const Complex* in = field(y, f);
        Complex* out = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) out[s] = implicit_rate(f, s) * in[s];
    }
    for (std::size_t i = base_; i < n_unknowns_; ++i) ydot[i] = 0.0;
}

void Hydrodynamics::explicit_rhs(const double* y, double* ydot) const {
    if (o_.variable_implicit) {
        rhs_part(y, ydot, LocalConstants::Part::explicit_part);
        return;
    }
    rhs(y, ydot);
    for (std::size_t f = 0; f < field_count(); ++f) {
        const Complex* in = field(y, f);
        Complex* out = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) out[s] -= implicit_rate(f, s) * in[s];
    }
}

void Hydrodynamics::solve_implicit(double gamma, const double* b, double* x) const {
    if (o_.variable_implicit) {
        // The preconditioner: velocity split into its longitudinal part, damped at nu_long k^2,
        // and its transverse part, at nu_hat k^2 (the viscous operator of a uniform state).
        const std::size_t d = static_cast<std::size_t>(d_);
        for (std::size_t s = 0; s < spec_; ++s) {
            const double k2 = grid_->k_squared(s);
            Complex kdotu = 0.0;
            for (std::size_t j = 0; j < d; ++j)
                kdotu += grid_->k(static_cast<int>(j), s) * field(b, 1 + j)[s];
            const double t = 1.0 / (1.0 + gamma * precondition_u_ * k2);
            const double l = 1.0 / (1.0 + gamma * precondition_long_ * k2);
            for (std::size_t j = 0; j < d; ++j) {
                const Complex along = k2 > 0 ? grid_->k(static_cast<int>(j), s) * kdotu / k2 : 0.0;
                field(x, 1 + j)[s] = (field(b, 1 + j)[s] - along) * t + along * l;
            }
            field(x, 0)[s] = field(b, 0)[s];
            field(x, d + 1)[s] = field(b, d + 1)[s] / (1.0 + gamma * precondition_b_ * k2);
        }
        for (std::size_t i = base_; i < n_unknowns_; ++i) x[i] = b[i];
        return;
    }
    for (std::size_t f = 0; f < field_count(); ++f) {
        const Complex* in = field(b, f);
        Complex* out = field(x, f);
        for (std::size_t s = 0; s < spec_; ++s)
            out[s] = in[s] / (1.0 - gamma * implicit_rate(f, s));
    }
    for (std::size_t i = base_; i < n_unknowns_; ++i) x[i] = b[i];
}

// M(k) of the linear theory (linear_theory.hpp) on every mode, from the same coefficients
// (set once, with the switches: cooling, the mu term; the energy equation below); lengths here
// are in l0, so rates per k^2 carry 1/l0^2 and k l0 is the grid's k.
void Hydrodynamics::linear_rhs(const double* y, double* ydot) const {
    const auto& c = linear_;
    const double per_k2 = 1.0 / (c.l0 * c.l0);
    const Complex I(0.0, 1.0);
    const Complex* a = field(y, 0);
    const Complex* b = field(y, static_cast<std::size_t>(d_ + 1));
    Complex* da = field(ydot, 0);
    Complex* db = field(ydot, static_cast<std::size_t>(d_ + 1));
    for (std::size_t s = 0; s < spec_; ++s) {
        const double k2 = grid_->k_squared(s) * per_k2;
        Complex kdotu = 0.0;
        for (int j = 0; j < d_; ++j) kdotu += grid_->k(j, s) * field(y, 1 + j)[s];
        da[s] = -I * kdotu;
        // Transverse parts relax at nu_hat k^2, the longitudinal part at nu_long k^2.
        for (int i = 0; i < d_; ++i) {
            const double ki = grid_->k(i, s);
            const Complex ui = field(y, 1 + i)[s];
            field(ydot, 1 + i)[s] = (0.5 * c.zeta_star - c.nu_hat * k2) * ui -
                                    (c.nu_long - c.nu_hat) * per_k2 * ki * kdotu -
                                    0.5 * I * ki * (c.c_n * a[s] + c.p_star * b[s]);
        }
        db[s] = o_.energy_equation ? -(2.0 / d_) * c.p_star * I * kdotu -
                                         (c.zeta_star * c.g_n + c.mu_term * k2) * a[s] -
                                         (0.5 * c.zeta_star + c.conduction * k2) * b[s]
                                   : Complex(0.0);
        for (std::size_t f = 0; f < field_count(); ++f) {
            if (grid_->nyquist(s)) field(ydot, f)[s] = 0.0;
        }
    }
    if (!holds_scalars()) return;
    ydot[base_] = 1.0;     // tau = tau_H at linear order
    ydot[base_ + 1] = 0.0; // no energy bookkeeping for the linearised equations
}

double Hydrodynamics::packing_potential(const double* y) const {
    if (!packing_on()) return 0.0;
    // p_s = A (rho - rho_s)^2 with A = packing_k (phi0/span)^2, rho_s = phi_s/phi0:
    // psi = A [rho^2 - 2 rho_s rho ln(rho/rho_s) - rho_s^2] above rho_s, 0 below.
    const double q = o_.phi0 / local_.packing_span;
    const double A = local_.packing_k * q * q, rs = local_.packing_onset / o_.phi0;
    spectral::RealField a;
    to_real(y, 0, a);
    double sum = 0.0;
    for (double ap : a) {
        const double rho = std::exp(ap);
        if (rho > rs) sum += A * (rho * rho - 2.0 * rs * rho * std::log(rho / rs) - rs * rs);
    }
    return communicator().sum(sum) / static_cast<double>(grid_->global_real_size());
}

StepLimits Hydrodynamics::step_limits(const double* y, bool implicit_diffusion) const {
    // On the n-grid (the padded grid would only add interpolated points).
    const std::size_t d = static_cast<std::size_t>(d_), nf = field_count();
    std::vector<spectral::RealField> v(nf);
    for (std::size_t f = 0; f < nf; ++f) to_real(y, f, v[f]);
    spectral::RealField div = grid_->real_field(0.0), du;
    spectral::SpectralField dhat;
    for (std::size_t j = 0; j < d; ++j) {
        const spectral::SpectralField uj(field(y, 1 + j), field(y, 1 + j) + spec_);
        grid_->derivative(uj, static_cast<int>(j), dhat);
        grid_->fft().backward(dhat, du);
        for (std::size_t p = 0; p < du.size(); ++p) div[p] += du[p];
    }
    const auto& m = o_.model;
    const double kmax = grid_->k_max(), k2 = d_ * kmax * kmax;
    const double nu_u0 = implicit_diffusion ? 0.5 * eta0_tilde_ : 0.0;
    const double nu_b0 =
        implicit_diffusion && o_.energy_equation ? (2.0 / d_) * kappa0_tilde_ : 0.0;
    double adv = 0.0, dif = 0.0, cool = 0.0, shock = 0.0;
    for (std::size_t p = 0; p < du.size(); ++p) {
        const double rho = std::exp(v[0][p]), theta = std::exp(v[d + 1][p]), s = std::sqrt(theta);
        const double phi = o_.phi0 * rho;
        double speed = 0.0;
        for (std::size_t j = 0; j < d; ++j) speed += std::abs(v[1 + j][p]);
        // c~^2 = theta c^2/2 in units of v_H^2 (c^2 in T/m, v_H^2 = 2 T_H/m).
        // The packed-phase pressure adds (1/2) d p_s/d rho (units n0 T_H over n0 m).
        double c2 = 0.5 * theta * m.sound_speed_squared(phi);
        c2 += 0.5 * packed_pressure_slope(local_, phi) * o_.phi0; // d phi/d rho = phi0
        speed += std::sqrt(d_ * c2);
        adv = std::max(adv, kmax * speed);
        const auto nu = diffusivities(rho, s);
        dif = std::max(dif,
                       k2 * std::max(std::abs(nu.longitudinal - nu_u0), std::abs(nu.heat - nu_b0)));
        cool = std::max(cool, 0.5 * units_.zeta_star * rho * m.chi(phi) / units_.chi0 * s);
        shock = std::max(shock, k2 * 0.5 * local_.shock_q * std::max(0.0, -div[p]));
    }
    auto inv = [](double r) { return r > 0 ? 1.0 / r : std::numeric_limits<double>::infinity(); };
    const auto& comm = communicator();
    if (implicit_diffusion && o_.variable_implicit) dif = shock = 0.0; // all of it implicit
    return {inv(comm.max(adv)), inv(comm.max(dif)), inv(comm.max(cool)), inv(comm.max(shock))};
}

// The preconditioner of the variable-coefficient split, (I - gamma L0)^-1 by FFT, with L0 the
// constant-coefficient diffusion at the state's largest local diffusivities (diffusivities).
void Hydrodynamics::precondition_at(const double* y) const {
    const std::size_t d = static_cast<std::size_t>(d_);
    spectral::RealField a, b;
    to_real(y, 0, a);
    to_real(y, d + 1, b);
    double nu_u = 0.0, nu_long = 0.0, nu_b = 0.0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        const auto nu = diffusivities(std::exp(a[p]), std::exp(0.5 * b[p]));
        nu_u = std::max(nu_u, nu.transverse);
        nu_long = std::max(nu_long, nu.longitudinal);
        nu_b = std::max(nu_b, nu.heat);
    }
    precondition_u_ = communicator().max(nu_u);
    precondition_long_ = communicator().max(nu_long);
    precondition_b_ = communicator().max(nu_b);
}

// The local diffusivities at rho = n/n0 and sqrt(theta): eta~/(2 rho) for the transverse
// velocity, ((2 - 2/d) eta~ + eta~_b)/(2 rho) for the longitudinal one, (2/d) kappa~/rho for
// ln theta (0 without the energy equation).
Hydrodynamics::Diffusivities Hydrodynamics::diffusivities(double rho, double sqrt_theta) const {
    const auto tr = o_.model.transport(units_.n0 * rho, 1.0);
    // With the Knudsen limit, the coefficients the right-hand side uses (local_terms.hpp).
    const double f = knudsen_factor(local_, rho, o_.model.chi(o_.phi0 * rho)) * sqrt_theta;
    const double eta = tr.eta * f * units_.eta_scale, eta_b = tr.eta_bulk * f * units_.eta_scale;
    return {eta / (2.0 * rho), ((2.0 - 2.0 / d_) * eta + eta_b) / (2.0 * rho),
            o_.energy_equation ? (2.0 / d_) * tr.kappa * f * units_.kappa_scale / rho : 0.0};
}

// The pointwise terms for padded points [p0, p0 + nb): the results overwrite the padded
// inputs (points do not interact).
template <int D>
bool Hydrodynamics::pointwise(std::size_t p0, std::size_t nb, std::size_t worker, double& clock,
                              double& loss, double& packing) const {
    constexpr std::size_t NF = D + 2, NFlux = D * (D + 1) / 2;
    LocalBlock<D> blk;
    for (std::size_t f = 0; f < NF; ++f) {
        blk.in[f] = pad_[f * (D + 1)].data() + p0;
        for (std::size_t j = 0; j < D; ++j) blk.grad[f][j] = pad_[f * (D + 1) + 1 + j].data() + p0;
        blk.out[f] = pad_[f].data() + p0;
    }
    for (std::size_t c = 0; c < NFlux; ++c) blk.F[c] = pad_[NF + c].data() + p0;
    for (std::size_t j = 0; j < D; ++j) blk.G[j] = pad_[NF + NFlux + j].data() + p0;
    for (std::size_t s = 0; s < kLocalScratch; ++s)
        blk.scratch[s] = block_[worker * kScratch + s].data();
    double* work = block_[worker * kScratch + kLocalScratch].data();
    if (local_.packing_k > 0) blk.packing_work = work;
    if (local_.shock_q > 0) blk.compression = compression_.data() + p0;
    if (!local_terms<D>(local_, blk, nb, clock, loss)) return false;
    if (blk.packing_work) {
        for (std::size_t i = 0; i < nb; ++i) packing += work[i];
    }
    return true;
}

// C = max(0, -div u~) from the padded gradients, smoothed by a Gaussian of one cell's width
// (through the n-grid's modes, which also truncates it), clipped at 0 against the ringing.
void Hydrodynamics::smoothed_compression() const {
    const std::size_t d = static_cast<std::size_t>(d_), np = compression_.size();
    for (std::size_t p = 0; p < np; ++p) {
        double div = 0.0;
        for (std::size_t j = 0; j < d; ++j) div += pad_[(1 + j) * (d + 1) + 1 + j][p];
        compression_[p] = std::max(0.0, -div);
    }
    grid_->from_padded(compression_, flux_hat_);
    for (std::size_t s = 0; s < spec_; ++s) flux_hat_[s] *= cell_smoothing_[s];
    grid_->to_padded(flux_hat_, compression_);
    for (double& c : compression_) c = std::max(0.0, c);
}

// T_g/T_H = (<rho theta> + (2/d) <rho u~^2>)/<rho> on the padded grid (its fields set), for
// the TC model's duration in mean free times at the current temperature.
double Hydrodynamics::mean_temperature_ratio() const {
    const std::size_t d = static_cast<std::size_t>(d_), np = pad_[0].size();
    const double* a = pad_[0].data();
    const double* b = pad_[(d + 1) * (d + 1)].data();
    double mass = 0.0, energy = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        double u2 = 0.0;
        for (std::size_t j = 0; j < d; ++j) {
            const double u = pad_[(1 + j) * (d + 1)][p];
            u2 += u * u;
        }
        const double rho = std::exp(a[p]);
        mass += rho;
        energy += rho * (std::exp(b[p]) + (2.0 / d_) * u2);
    }
    double sums[2] = {mass, energy};
    communicator().sum(sums, 2);
    return sums[1] / sums[0];
}

// The TC model's duration and the packed-phase pressure's strength at the gas's mean
// temperature T_g/T_H (mean_temperature_ratio).
void Hydrodynamics::follow_mean_temperature(double ratio) const {
    if (o_.tc > 0) local_.tc_rate = tc_rate_for(o_.tc, ratio);
    // K n_max T_g in units of n0 T_H, n_max = n0 phi_max/phi0.
    if (o_.packing_pressure > 0)
        local_.packing_k =
            o_.packing_pressure * ratio * (local_.packing_onset + local_.packing_span) / o_.phi0;
}

void Hydrodynamics::nonlinear_rhs(const double* y, double* ydot) const {

    const std::size_t nf = field_count(), d = static_cast<std::size_t>(d_);
    const std::size_t B = d + 1; // index of b
    // 1. Fields and their gradients onto the padded grid: pad_[f*(d+1)] = field f,
    //    pad_[f*(d+1) + 1 + j] = d_j field f.
    for (std::size_t f = 0; f < nf; ++f) {
        grid_->to_padded(field(y, f), pad_[f * (d + 1)]);
        for (std::size_t j = 0; j < d; ++j)
            grid_->to_padded(field(y, f), pad_[f * (d + 1) + 1 + j], static_cast<int>(j));
    }
    // 2. Pointwise terms on the padded grid, a cache-sized block at a time.
    // Results in pad_: [0..nf) tendencies, then F_ij (i <= j), then G_j.
    const std::size_t np = pad_[0].size();
    if (local_.shock_q > 0) smoothed_compression();
    const bool diffusion_only = local_.part == LocalConstants::Part::diffusion;
    if ((o_.tc > 0 || o_.packing_pressure > 0) && !diffusion_only)
        follow_mean_temperature(mean_temperature_ratio()); // T_g/T_H
    // Blocks are independent: with continuum.threads > 1 they are shared out (OpenMP), and
    // the clock and loss are summed afterwards in block order, so the result is the same
    // bit for bit for any number of threads.
    const auto blocks = static_cast<long>((np + kBlock - 1) / kBlock);
    partial_.assign(3 * static_cast<std::size_t>(blocks), 0.0);
    int bad = 0;
#pragma omp parallel for num_threads(o_.threads) schedule(static) reduction(| : bad)
    for (long b = 0; b < blocks; ++b) {
#ifdef _OPENMP
        const auto worker = static_cast<std::size_t>(omp_get_thread_num());
#else
        const std::size_t worker = 0;
#endif
        const std::size_t p0 = static_cast<std::size_t>(b) * kBlock;
        const std::size_t nb = std::min(kBlock, np - p0);
        double* sums = partial_.data() + 3 * static_cast<std::size_t>(b);
        double& c0 = sums[0];
        double& l0 = sums[1];
        double& w0 = sums[2];
        const bool finite = d_ == 2 ? pointwise<2>(p0, nb, worker, c0, l0, w0)
                                    : pointwise<3>(p0, nb, worker, c0, l0, w0);
        bad |= finite ? 0 : 1;
    }
    // Every rank throws or none does (a collective call must not wait for a rank that left).
    if (communicator().max(bad))
        throw std::runtime_error("non-finite density or temperature in the right-hand side");
    double sums[3] = {0.0, 0.0, 0.0}; // clock, loss, packing
    for (long b = 0; b < blocks; ++b)
        for (std::size_t q = 0; q < 3; ++q)
            sums[q] += partial_[3 * static_cast<std::size_t>(b) + q];
    communicator().sum(sums, 3);
    const double clock = sums[0], loss = sums[1], packing = sums[2];

    const std::size_t F0 = nf, G0 = nf + d * (d + 1) / 2;
    // 3. Back to the n-grid (truncation), then the flux divergences in spectral space.
    for (std::size_t f = 0; f < nf; ++f) grid_->from_padded(pad_[f], field(ydot, f));
    const Complex I(0.0, 1.0);
    std::size_t c = 0;
    for (std::size_t i = 0; i < d; ++i)
        for (std::size_t j = i; j < d; ++j, ++c) {
            grid_->from_padded(pad_[F0 + c], flux_hat_);
            for (std::size_t s = 0; s < spec_; ++s) {
                if (grid_->nyquist(s)) continue;
                // -1/2 d_j F_ij into u_i, and (symmetric) -1/2 d_i F_ij into u_j.
                field(ydot, 1 + i)[s] -= 0.5 * I * grid_->dk(static_cast<int>(j), s) * flux_hat_[s];
                if (i != j)
                    field(ydot, 1 + j)[s] -=
                        0.5 * I * grid_->dk(static_cast<int>(i), s) * flux_hat_[s];
            }
        }
    if (o_.energy_equation)
        for (std::size_t j = 0; j < d; ++j) {
            grid_->from_padded(pad_[G0 + j], flux_hat_);
            for (std::size_t s = 0; s < spec_; ++s)
                if (!grid_->nyquist(s))
                    field(ydot, B)[s] +=
                        (2.0 / d_) * I * grid_->dk(static_cast<int>(j), s) * flux_hat_[s];
        }
    // 4. Filter, and the energy it takes (filter_energy).
    const double filter_rate = books_filter() ? filter_power(y, ydot) : 0.0;
    for (std::size_t f = 0; f < nf; ++f) {
        Complex* dst = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) dst[s] *= filter_[s];
    }
    if (!holds_scalars()) return;
    if (diffusion_only) { // the clock and the booked energies are the explicit part's
        for (std::size_t i = base_; i < n_unknowns_; ++i) ydot[i] = 0.0;
        // ... except what the filter takes of the diffusion, booked with the part it acts on
        if (books_filter()) ydot[filter_index()] = -filter_rate;
        return;
    }
    scalar_tendencies(y, ydot, clock, loss, packing,
                      static_cast<double>(grid_->global_padded_size()));
    if (books_filter()) ydot[filter_index()] = -filter_rate + units_.zeta_star * y[filter_index()];
}

// P_f = (1/N) sum_x [E a'_r + 2 rho u~.u~'_r + e b'_r], E = rho u~^2 + e, e = (d/2) rho theta,
// at the n-grid's points x, with q'_r the part (F - 1) q' of each tendency that the filter F
// removes: the same weights as field_means' energy, so that the booked loss and the measured
// energy see one grid.
double Hydrodynamics::filter_power(const double* y, const double* ydot) const {
    const std::size_t nf = field_count(), d = static_cast<std::size_t>(d_), B = d + 1;
    if (grid_fields_.size() < nf + 1) grid_fields_.assign(nf + 1, spectral::RealField());
    for (std::size_t f = 0; f < nf; ++f) to_real(y, f, grid_fields_[f]);
    // The fields become their energy weights in place: a -> E, u~ -> 2 rho u~, b -> e.
    auto* w = grid_fields_.data();
    for (std::size_t p = 0; p < w[0].size(); ++p) {
        const double rho = std::exp(w[0][p]), e = 0.5 * d_ * rho * std::exp(w[B][p]);
        double flow = 0.0;
        for (std::size_t i = 0; i < d; ++i) {
            flow += w[1 + i][p] * w[1 + i][p];
            w[1 + i][p] *= 2.0 * rho;
        }
        w[0][p] = rho * flow + e;
        w[B][p] = e;
    }
    auto& removed = grid_fields_[nf];
    double power = 0.0;
    for (std::size_t f = 0; f < nf; ++f) {
        const Complex* q = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) flux_hat_[s] = (filter_[s] - 1.0) * q[s];
        grid_->fft().backward(flux_hat_, removed);
        for (std::size_t p = 0; p < removed.size(); ++p) power += w[f][p] * removed[p];
    }
    return communicator().sum(power) / static_cast<double>(grid_->global_real_size());
}

// The collision clock, the dissipated energy and the packed-phase store from their sums over
// the points of the grid they were taken on (hydrodynamics.hpp: dissipated, packing_store).
void Hydrodynamics::scalar_tendencies(const double* y, double* ydot, double clock, double loss,
                                      double packing, double points) const {
    ydot[base_] = clock / points;
    ydot[base_ + 1] =
        o_.cooling && o_.energy_equation
            ? 0.5 * d_ * units_.zeta_star * loss / points + units_.zeta_star * y[base_ + 1]
            : 0.0;
    if (packing_on()) ydot[base_ + 2] = -packing / points + units_.zeta_star * y[base_ + 2];
}

// The right-hand side of fluctuating runs in a form that keeps the energy on the n-grid
// (docs/physics.md section 4): every product at the grid's points, every derivative the
// compact one (odd: sum f D g = -sum g D f), and each tendency written so that the energy
// sum_x [rho u~^2 + e], e = (d/2) rho theta, changes only by the cooling:
//   rho' = -D.(rho u~),                                        a' = rho'/rho
//   rho u~_a' = -(1/2) [D_j(rho u~_j u~_a) + rho u~_j D_j u~_a - u~_a D_j(rho u~_j)]
//               - (1/2) D_j Pi_aj + (zeta*/2) rho u~_a
//   e' = -D.(e u~) - p div u~ + (1/2) eta S:S + eta_b (div u~)^2 + D.Q + zeta* e (1 - cooling)
//   b' = e'/e - a'
// with Pi = p I - eta_b div u~ I - eta S, p = rho theta p*, S = D u~ + (D u~)^T - (2/d) div u~,
// and Q = rho theta G the heat flux of the kernel (local_terms.hpp). The advection's split is
// the kinetic-energy-preserving one (its three terms cancel in the energy by summation by
// parts), the pressure and viscous work leave the flow as -u~ . D Pi and reach the heat as
// -Pi : D u~, the same sum. The pseudo-spectral form (nonlinear_rhs) loses that identity once
// the fields vary by tens of per cent from cell to cell, as the noise makes them at 10-30
// particles per cell. The packed-phase pressure p_s joins p in Pi; its work p_s div u~ goes to
// its store, not to the heat (as in nonlinear_rhs). Only the fields' missing Nyquist modes,
// dropped from the tendencies, remain of the discretisation's energy error.
void Hydrodynamics::conservative_rhs(const double* y, double* ydot) const {
    const std::size_t d = static_cast<std::size_t>(d_), B = d + 1, np = grid_->real_size();
    const std::size_t nf = field_count();
    const auto& fft = grid_->fft();
    // Scratch kept between calls (a right-hand side's worth of fields: allocating it per call
    // costs more than the transforms on small grids).
    auto& W = scratch_;
    const std::size_t fields_needed = 2 * nf + 5 * d + 3 * d * d + 15;
    if (W.size() < fields_needed) W.assign(fields_needed, spectral::RealField(np));
    if (scratch_hat_.size() < 3) scratch_hat_.assign(3, spectral::SpectralField(spec_));
    std::size_t next = 0;
    auto take = [&](std::size_t count) {
        spectral::RealField* first = W.data() + next;
        next += count;
        return first;
    };
    spectral::SpectralField &hat = scratch_hat_[0], &acc = scratch_hat_[1], &sum = scratch_hat_[2];
    auto derivative = [&](const Complex* in, int j, spectral::RealField& out) {
        for (std::size_t s = 0; s < spec_; ++s)
            acc[s] = grid_->nyquist(s) ? Complex(0.0) : Complex(0.0, grid_->dk(j, s)) * in[s];
        fft.backward(acc, out);
    };
    // sum_j D_j of the given real fields, accumulated into the spectral `sum`.
    auto add_divergence = [&](const std::vector<const spectral::RealField*>& comps, double w) {
        for (std::size_t j = 0; j < d; ++j) {
            fft.forward(*comps[j], hat);
            for (std::size_t s = 0; s < spec_; ++s)
                if (!grid_->nyquist(s))
                    sum[s] += w * Complex(0.0, grid_->dk(static_cast<int>(j), s)) * hat[s];
        }
    };
    spectral::RealField *f = take(nf), *ga = take(d), *gb = take(d);
    spectral::RealField* Gu = take(d * d); // Gu[a d + j] = D_j u_a
    for (std::size_t k = 0; k < nf; ++k) to_real(y, k, f[k]);
    for (std::size_t j = 0; j < d; ++j) {
        derivative(field(y, 0), static_cast<int>(j), ga[j]);
        derivative(field(y, B), static_cast<int>(j), gb[j]);
        for (std::size_t a = 0; a < d; ++a)
            derivative(field(y, 1 + a), static_cast<int>(j), Gu[a * d + j]);
    }
    spectral::RealField &rho = *take(1), &phi = *take(1), &chi = *take(1), &p_star = *take(1),
                        &eta_c = *take(1), &eta_b_c = *take(1), &kappa_c = *take(1),
                        &mu_c = *take(1);
    bool finite = true;
    for (std::size_t p = 0; p < np; ++p) {
        rho[p] = std::exp(f[0][p]);
        phi[p] = o_.phi0 * rho[p];
        finite = finite && rho[p] <= 1e300 && f[B][p] <= 690.0; // false for inf and NaN
    }
    if (!finite)
        throw std::runtime_error("non-finite density or temperature in the right-hand side");
    local_.model.local_block(
        local_.transport, phi.data(), np,
        {chi.data(), p_star.data(), eta_c.data(), eta_b_c.data(), kappa_c.data(), mu_c.data()});
    // The TC model's duration and the packed-phase pressure's strength follow the gas's mean
    // temperature T_g/T_H = (<rho theta> + (2/d) <rho u~^2>)/<rho> (as in nonlinear_rhs).
    if (o_.tc > 0 || o_.packing_pressure > 0) {
        double m = 0.0, en = 0.0;
        for (std::size_t p = 0; p < np; ++p) {
            double u2 = 0.0;
            for (std::size_t a = 0; a < d; ++a) u2 += f[1 + a][p] * f[1 + a][p];
            m += rho[p];
            en += rho[p] * (std::exp(f[B][p]) + (2.0 / d_) * u2);
        }
        follow_mean_temperature(en / m);
    }
    const auto& k = local_;
    const double zeta = k.zeta_star, two_over_d = 2.0 / d_, half_d = 0.5 * d_;
    double packing = 0.0; // sum of p_s div u~: what the packed-phase pressure stores
    const double heating = k.viscous_heating ? 1.0 : 0.0, energy = k.energy_equation ? 1.0 : 0.0;
    // Fluxes at the points: rho u~ (mass), rho u~_j u~_a, Pi_aj, e u~ - Q (energy).
    spectral::RealField *mass = take(d), *adv = take(d * d), *Pi = take(d * d), *eflux = take(d);
    spectral::RealField &e = *take(1), &source = *take(1), &rate_a = *take(1), &clock_p = *take(1),
                        &loss_p = *take(1), &rate_e = *take(1), &part = *take(1);
    spectral::RealField* rate_m = take(d);
    for (std::size_t p = 0; p < np; ++p) {
        const double r = rho[p], theta = std::exp(f[B][p]), s = std::sqrt(theta);
        const double eta = eta_c[p] * s * k.eta_scale, eta_b = eta_b_c[p] * s * k.eta_scale;
        const double kappa = kappa_c[p] * s * k.kappa_scale, mu = mu_c[p] * theta * s * k.mu_scale;
        e[p] = half_d * r * theta;
        double div = 0.0;
        for (std::size_t a = 0; a < d; ++a) div += Gu[a * d + a][p];
        double SS = 0.0;
        const double pressure = r * theta * p_star[p], ps = packed_pressure(k, phi[p]);
        packing += ps * div;
        for (std::size_t a = 0; a < d; ++a) {
            mass[a][p] = r * f[1 + a][p];
            for (std::size_t j = 0; j < d; ++j) {
                const double S =
                    Gu[a * d + j][p] + Gu[j * d + a][p] - (a == j ? two_over_d * div : 0.0);
                SS += S * S;
                adv[a * d + j][p] = r * f[1 + j][p] * f[1 + a][p];
                Pi[a * d + j][p] = (a == j ? pressure + ps - eta_b * div : 0.0) - eta * S;
            }
        }
        for (std::size_t j = 0; j < d; ++j) {
            // Q_j = rho theta G_j = kappa theta d_j b + mu rho d_j a (the kernel's G times rho
            // theta).
            const double Q = energy * (kappa * theta * gb[j][p] + mu * r * ga[j][p]);
            eflux[j][p] = e[p] * f[1 + j][p] - Q;
        }
        const double collide = r * chi[p] / k.chi0 * s;
        const double inelastic =
            k.tc_rate > 0.0 ? std::exp(-k.tc_rate / k.chi0 * r * chi[p] * s) : 1.0;
        source[p] = energy * (-pressure * div + heating * (0.5 * eta * SS + eta_b * div * div) +
                              zeta * e[p] * (k.hcs - inelastic * collide));
        clock_p[p] = collide;
        loss_p[p] = inelastic * collide * r * theta;
        // The pointwise parts of rho u~_a': -(1/2)[rho u~_j D_j u~_a] + (zeta*/2) rho u~_a.
        for (std::size_t a = 0; a < d; ++a) {
            double conv = 0.0;
            for (std::size_t j = 0; j < d; ++j) conv += f[1 + j][p] * Gu[a * d + j][p];
            rate_m[a][p] = -0.5 * r * conv + k.hcs * 0.5 * zeta * r * f[1 + a][p];
        }
    }
    // Continuity: rho' = -D.(rho u~).
    auto zero_sum = [&] { std::fill(sum.begin(), sum.end(), Complex(0.0)); };
    {
        zero_sum();
        std::vector<const spectral::RealField*> c;
        for (std::size_t j = 0; j < d; ++j) c.push_back(&mass[j]);
        add_divergence(c, -1.0);
        fft.backward(sum, rate_a); // rho'
    }
    // Momentum: the divergence parts -(1/2) D_j (rho u~_j u~_a + Pi_aj), then + (1/2) u~_a D.(rho
    // u~).
    for (std::size_t a = 0; a < d; ++a) {
        zero_sum();
        std::vector<const spectral::RealField*> ca, cp;
        for (std::size_t j = 0; j < d; ++j) {
            ca.push_back(&adv[a * d + j]);
            cp.push_back(&Pi[a * d + j]);
        }
        add_divergence(ca, -0.5);
        add_divergence(cp, -0.5);
        fft.backward(sum, part);
        for (std::size_t p = 0; p < np; ++p)
            rate_m[a][p] += part[p] - 0.5 * f[1 + a][p] * rate_a[p]; // u_a D.(rho u) = -u_a rho'
    }
    // Energy: e' = -D.(e u~ - Q) + source.
    {
        zero_sum();
        std::vector<const spectral::RealField*> c;
        for (std::size_t j = 0; j < d; ++j) c.push_back(&eflux[j]);
        add_divergence(c, -1.0);
        fft.backward(sum, rate_e);
    }
    // The tendencies of a, u~, b at the points, T[0..nf).
    spectral::RealField* T = take(nf);
    for (std::size_t p = 0; p < np; ++p) {
        T[0][p] = rate_a[p] / rho[p];
        for (std::size_t a = 0; a < d; ++a) T[1 + a][p] = rate_m[a][p] / rho[p];
        T[B][p] = energy * ((rate_e[p] + source[p]) / e[p] - rate_a[p] / rho[p]);
    }
    // The energy rate sum_x [E a' + 2 rho u~.u~' + e b'], E = rho u~^2 + e, of tendencies at the
    // points (exactly the cooling's, by the forms above) and of what the spectral state keeps
    // of them (no Nyquist modes, the filter if one is asked for): the difference goes to the
    // heat as one uniform rate of ln theta (last_nyquist_rate_, booked by the integrator as
    // nyquist_energy_correction), so the grid's unrepresented modes give their energy to the
    // heat, as dissipation would, instead of losing it.
    auto energy_rate = [&](const spectral::RealField* t) {
        double total = 0.0;
        for (std::size_t p = 0; p < np; ++p) {
            double flow = 0.0, power = 0.0;
            for (std::size_t a = 0; a < d; ++a) {
                flow += f[1 + a][p] * f[1 + a][p];
                power += f[1 + a][p] * t[1 + a][p];
            }
            total += (rho[p] * flow + e[p]) * t[0][p] + 2.0 * rho[p] * power + e[p] * t[B][p];
        }
        return total;
    };
    const double rate_points = energy_rate(T);
    for (std::size_t fi = 0; fi < nf; ++fi) {
        from_real(T[fi], fi, ydot);
        Complex* dst = field(ydot, fi);
        for (std::size_t s = 0; s < spec_; ++s) dst[s] *= filter_[s];
        to_real(ydot, fi, T[fi]);
    }
    double heat = 0.0;
    for (std::size_t p = 0; p < np; ++p) heat += e[p];
    last_nyquist_rate_ = energy * (rate_points - energy_rate(T)) / heat;
    field(ydot, B)[0] += static_cast<double>(np) * last_nyquist_rate_;
    if (!holds_scalars()) return;
    double clock = 0.0, loss = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        clock += clock_p[p];
        loss += loss_p[p];
    }
    scalar_tendencies(y, ydot, clock, loss, packing,
                      static_cast<double>(grid_->global_real_size()));
}

// The random stress and heat flux over dt as a substep of their own, on the n-grid
// (docs/physics.md section 4, "Fluctuating hydrodynamics"). They live on the cells' corners:
// each corner draws its own, with a mean of the variances of the 2^d cells around
// it (geometric, capped at 2^d times the least), so that the noise a cell receives vanishes
// with its own heat (and with any neighbour's) and comes from its 2^d corners only. The corners
// reach the cells through the compact difference D_j (symbol i (2/h) sin(k_j h/2) prod_(m != j)
// cos(k_m h/2)), which is also the derivative of the deterministic dissipation in fluctuating runs
// (use_compact_derivatives): at constant coefficients the noise's covariance operator is then
// exactly the dissipation's, so the equilibrium spectra hold at every shell (discrete
// fluctuation-dissipation balance). D_j = -G_j^T with G_j the difference from the cells to the
// corners, so the momentum kick dm_a = rho du~_a = -(1/2) dt D_j S~_aj raises the flow energy sum
// rho u~^2 by sum_corners dt S~ : G u~ + sum_cells dm^2/rho and leaves the momentum alone (sum dm =
// 0). Each corner's work is paid by its 2^d cells in equal parts; each cell pays its own dm^2/rho
// and takes the random heat flux, -dt D.X~ (which sums to zero), in the form
//   b' = b + db - var(db)/2 - dm^2/(rho e),   db = -dt (W + D.X~)/e,
// with var(db) the exact variance of db given the state (db is Gaussian: linear in the
// normals), so that e' > 0 always and E[e'] = e - dm^2/rho + O((dm^2/(rho e))^2) at every cell.
// The fields lose the Nyquist modes of the kicks and the heat flux, which they do not carry (a
// row average in u~ and ln theta: the only part that is not local). What is left of the pathwise
// change of the total energy is of second order and zero in the mean; a uniform factor on theta
// removes it, so that the total energy is kept to round-off (its size is booked:
// noise_energy_correction).
double Hydrodynamics::random_substep(double* y, double dt, Random& rng, double split_above) const {
    const std::size_t d = static_cast<std::size_t>(d_), B = d + 1, np = grid_->real_size();
    const std::size_t nf = field_count(), nc = std::size_t{1} << d;
    const auto n = static_cast<std::size_t>(o_.grid);
    if (corner_cells_.empty()) {
        corner_cells_.resize(np * nc);
        for (std::size_t c = 0; c < np; ++c) {
            const std::size_t at[3] = {c % n, (c / n) % n, d == 3 ? c / (n * n) : 0};
            for (std::size_t o = 0; o < nc; ++o) {
                std::size_t q = 0, stride = 1;
                for (std::size_t j = 0; j < d; ++j, stride *= n)
                    q += ((at[j] + ((o >> j) & 1)) % n) * stride;
                corner_cells_[c * nc + o] = q;
            }
        }
    }
    auto& W = noise_scratch_; // kept between calls
    if (W.size() < nf + d * d + d + 17) W.assign(nf + d * d + d + 17, spectral::RealField(np));
    std::size_t next = 0;
    auto take = [&](std::size_t count) {
        spectral::RealField* first = W.data() + next;
        next += count;
        return first;
    };
    spectral::RealField* f = take(nf);
    for (std::size_t k = 0; k < nf; ++k) to_real(y, k, f[k]);
    // Coefficients at T = 1 of the local density (the kernel's, local_terms.hpp).
    spectral::RealField &rho = *take(1), &phi = *take(1), &chi = *take(1), &p_star = *take(1),
                        &eta = *take(1), &eta_b = *take(1), &kappa = *take(1), &mu = *take(1);
    for (std::size_t p = 0; p < np; ++p) {
        rho[p] = std::exp(f[0][p]);
        phi[p] = o_.phi0 * rho[p];
    }
    local_.model.local_block(
        local_.transport, phi.data(), np,
        {chi.data(), p_star.data(), eta.data(), eta_b.data(), kappa.data(), mu.data()});
    auto energy = [&](const spectral::RealField* g) {
        double sum = 0.0;
        for (std::size_t p = 0; p < np; ++p) {
            double e = 0.5 * d_ * std::exp(g[B][p]);
            for (std::size_t a = 0; a < d; ++a) e += g[1 + a][p] * g[1 + a][p];
            sum += rho[p] * e;
        }
        return sum;
    };
    const double energy_before = energy(f);
    // The cells' noise variances (per unit white noise).
    spectral::RealField &v_eta = *take(1), &v_b = *take(1), &v_x = *take(1);
    const double alpha = local_.model.alpha;
    for (std::size_t p = 0; p < np; ++p) {
        const double theta = std::exp(f[B][p]), t32 = theta * std::sqrt(theta);
        const double stress = o_.granular_noise
                                  ? a_eta_ * physics::measured_stress_noise_ratio(alpha, phi[p])
                                  : a_eta_;
        v_eta[p] = stress * t32 * eta[p];
        v_b[p] = stress * t32 * eta_b[p];
        v_x[p] = a_kappa_ * theta * t32 * kappa[p];
    }
    // White noise in space and time: each corner's normal over sqrt(cell volume x dt).
    const double h = grid_->spacing();
    const double white2 = 1.0 / (std::pow(h, d_) * dt), white = std::sqrt(white2);
    const double g = 1.0 / std::ldexp(h, d_ - 1); // the corner differences' 1/(2^(d-1) h)
    auto sign = [](std::size_t o, std::size_t j) { return ((o >> j) & 1) ? 1.0 : -1.0; };
    // A corner's variance from its 2^d cells': their geometric mean, capped at 2^d times the
    // least, so that it vanishes with any of their heat. The mean matters once the cells'
    // variances scatter (ln theta by 0.3 at 10 particles per cell): against the equilibrium
    // spectra there (8 runs, shells 2-15) the harmonic mean gives S_perp 8 % and S_nn 10 % low,
    // the arithmetic one 6 % and 15 % high, the geometric one 1.000 +- 0.010 and 2 % high
    // (docs/physics.md section 4): it averages in log space, as the equations' variables do.
    auto corner_mean = [&](const spectral::RealField& v, const std::size_t* cells) {
        double logs = 0.0, least = v[cells[0]];
        for (std::size_t o = 0; o < nc; ++o) {
            if (!(v[cells[o]] > 0)) return 0.0;
            logs += std::log(v[cells[o]]);
            least = std::min(least, v[cells[o]]);
        }
        return std::min(std::exp(logs / static_cast<double>(nc)), static_cast<double>(nc) * least);
    };
    // The fields do not carry the Nyquist modes (no dissipation acts on them): from_real below
    // drops them from u~' and b', and with them a share of the kicks' energy and of db's
    // variance: 2/n of a corner difference's power in a uniform state (d (n/2)^d over all
    // modes, d (n/2)^(d-1) on the Nyquist planes), otherwise what each substep measures below
    // (at 10 particles per cell, 2/n left a bias of -2.5e-2 in the uniform factor over 100 tau;
    // measured, -2e-3 to +2e-5). The heat pays for the kick's energy and takes the Ito term of
    // what is kept. Dropping them from the fields, not from the kicks, keeps each cell's charge
    // its own: a projected kick would bring a cold cell a row average of its neighbours' kicks
    // to pay for.
    const double kept = 1.0 - 2.0 / static_cast<double>(n);
    spectral::RealField* dm = take(d);
    spectral::RealField &div_x = *take(1), &work = *take(1), &var_de = *take(1);
    for (std::size_t a = 0; a < d; ++a) std::fill(dm[a].begin(), dm[a].end(), 0.0);
    for (auto* r : {&div_x, &work, &var_de}) std::fill(r->begin(), r->end(), 0.0);
    // Pass 1, the state alone: each corner's variances and velocity gradient A_aj = G_j u~_a,
    // and the variance of every cell's db (known before any normal is drawn).
    spectral::RealField *cv = take(3), *cA = take(d * d); // ve, vb, vx; A[a d + j] per corner
    const double share = 1.0 / static_cast<double>(nc);
    for (std::size_t c = 0; c < np; ++c) {
        const std::size_t* cells = corner_cells_.data() + c * nc;
        const double ve = cv[0][c] = corner_mean(v_eta, cells);
        const double vb = cv[1][c] = corner_mean(v_b, cells);
        const double vx = cv[2][c] = corner_mean(v_x, cells);
        double A[3][3], trA = 0.0, dev2 = 0.0;
        for (std::size_t a = 0; a < d; ++a)
            for (std::size_t j = 0; j < d; ++j) {
                double sum = 0.0;
                for (std::size_t o = 0; o < nc; ++o) sum += sign(o, j) * f[1 + a][cells[o]];
                A[a][j] = cA[a * d + j][c] = g * sum;
            }
        for (std::size_t a = 0; a < d; ++a) trA += A[a][a];
        for (std::size_t a = 0; a < d; ++a)
            for (std::size_t j = 0; j < d; ++j) {
                const double sym = 0.5 * (A[a][j] + A[j][a]) - (a == j ? trA / d_ : 0.0);
                dev2 += sym * sym;
            }
        // The corner's work S~ : A has variance white^2 [ve 2 A_dev : A_dev + vb (tr A)^2].
        const double var_w = white2 * (2.0 * ve * dev2 + vb * trA * trA) * share * share;
        const double var_q = white2 * vx * d_ * g * g;
        for (std::size_t o = 0; o < nc; ++o) var_de[cells[o]] += dt * dt * (var_w + var_q);
    }
    const double half_d = 0.5 * d_;
    {
        double largest = 0.0; // the largest var(db) over the cells
        for (std::size_t p = 0; p < np; ++p) {
            const double e = half_d * rho[p] * std::exp(f[B][p]);
            largest = std::max(largest, var_de[p] / (e * e));
        }
        if (largest > split_above) return largest; // the caller splits the substep
    }
    // Pass 2: the draws, corner by corner, and what they bring each cell.
    for (std::size_t c = 0; c < np; ++c) {
        const std::size_t* cells = corner_cells_.data() + c * nc;
        const double s_eta = white * std::sqrt(cv[0][c]), s_b = white * std::sqrt(cv[1][c]);
        const double s_q = white * std::sqrt(cv[2][c]);
        // S~ = s_eta (N - tr N/d) + s_b w with N symmetric, N_aa = sqrt(2) w_aa, N_aj = w_aj
        // (a < j): <N_ij N_kl> = d_ik d_jl + d_il d_jk.
        double S[3][3], X[3], diag[3], trace = 0.0;
        for (std::size_t a = 0; a < d; ++a) trace += diag[a] = std::sqrt(2.0) * rng.normal();
        const double bulk = s_b * rng.normal();
        for (std::size_t a = 0; a < d; ++a) {
            S[a][a] = s_eta * (diag[a] - trace / d_) + bulk;
            for (std::size_t j = a + 1; j < d; ++j) S[a][j] = S[j][a] = s_eta * rng.normal();
        }
        for (std::size_t j = 0; j < d; ++j) X[j] = s_q * rng.normal();
        double w = 0.0; // the corner's work S~ : A
        for (std::size_t a = 0; a < d; ++a)
            for (std::size_t j = 0; j < d; ++j) w += S[a][j] * cA[a * d + j][c];
        for (std::size_t o = 0; o < nc; ++o) {
            const std::size_t p = cells[o];
            double q = 0.0;
            for (std::size_t j = 0; j < d; ++j) {
                const double sg = g * sign(o, j); // D_j gets -sg X_c; dm_a = -dt/2 D_j S_aj
                q -= sg * X[j];
                for (std::size_t a = 0; a < d; ++a) dm[a][p] += 0.5 * dt * sg * S[a][j];
            }
            div_x[p] += q;
            work[p] += w * share;
        }
    }
    // The share of the kicks' flow energy sum dm^2/rho that the fields keep once from_real
    // drops the Nyquist modes of u~ + dm/rho: measured on this substep's kicks (2/n of it in a
    // uniform state; in a rough one the division by rho moves power into and out of them), so
    // that the heat pays for what the flow gets.
    double kick_kept = kept;
    {
        const auto& fft = grid_->fft();
        spectral::SpectralField hat;
        spectral::RealField du(np);
        double all = 0.0, held = 0.0;
        for (std::size_t a = 0; a < d; ++a) {
            for (std::size_t p = 0; p < np; ++p) {
                du[p] = dm[a][p] / rho[p];
                all += dm[a][p] * du[p];
            }
            fft.forward(du, hat);
            for (std::size_t s = 0; s < spec_; ++s)
                if (grid_->nyquist(s)) hat[s] = 0.0;
            fft.backward(hat, du);
            for (std::size_t p = 0; p < np; ++p) held += rho[p] * du[p] * du[p];
        }
        if (all > 0) kick_kept = held / all;
    }
    // db in every cell, then the share of its variance that ln theta keeps once from_real
    // drops the Nyquist modes of b': measured on this substep's db, weighted by the heat
    // (what the energy's second order sees); 1 - 2/n of the heat flux's in a uniform state.
    spectral::RealField& db = div_x; // reused: div_x is read for the last time here
    double weighted = 0.0, held = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        const double e = half_d * rho[p] * std::exp(f[B][p]);
        db[p] = -dt * (work[p] + div_x[p]) / e;
        weighted += e * db[p] * db[p];
    }
    {
        const auto& fft = grid_->fft();
        spectral::SpectralField hat;
        spectral::RealField kept_db(np);
        fft.forward(db, hat);
        for (std::size_t s = 0; s < spec_; ++s)
            if (grid_->nyquist(s)) hat[s] = 0.0;
        fft.backward(hat, kept_db);
        for (std::size_t p = 0; p < np; ++p)
            held += half_d * rho[p] * std::exp(f[B][p]) * kept_db[p] * kept_db[p];
    }
    const double db_kept = weighted > 0 ? held / weighted : kept;
    double worst = 0.0, worst_theta = 0.0; // the largest var(db), where, and its theta
    std::size_t worst_at = 0;
    for (std::size_t p = 0; p < np; ++p) {
        const double r = rho[p], e = half_d * r * std::exp(f[B][p]);
        double kick2 = 0.0; // the kick's flow energy that from_real keeps (below)
        for (std::size_t a = 0; a < d; ++a) {
            kick2 += dm[a][p] * dm[a][p] * kick_kept;
            f[1 + a][p] += dm[a][p] / r;
        }
        const double var_db = var_de[p] / (e * e);
        if (var_db > worst) {
            worst = var_db;
            worst_at = p;
            worst_theta = std::exp(f[B][p]);
        }
        f[B][p] += db[p] - 0.5 * db_kept * var_db - kick2 / (r * e);
    }
    // One substep's random fluxes should move a small part of a cell's heat. Once they move
    // more than all of it (var(ln theta) > 1) the step is too long for the cell, or the cell
    // holds too few particles for fluctuating hydrodynamics to hold there.
    if (worst > 1.0) {
        const double per_cell = physics::number_density(d_, o_.phi0) * std::pow(o_.L / o_.grid, d_);
        char msg[400];
        std::snprintf(msg, sizeof msg,
                      "the random fluxes of one step moved more than the heat of cell [%zu, "
                      "%zu] (variance of ln T %.3g, T/T_H = %.3g): %.3g particles per cell are "
                      "too few for fluctuating hydrodynamics here (use larger cells or a "
                      "shorter continuum.fixed_step)",
                      worst_at % n, (worst_at / n) % n, worst, worst_theta, per_cell);
        throw std::runtime_error(msg);
    }
    for (std::size_t k = 1; k < nf; ++k) from_real(f[k], k, y);
    // The second-order rest: theta times one factor so that the total energy is as before.
    for (std::size_t k = 1; k < nf; ++k) to_real(y, k, f[k]);
    double flow = 0.0, heat = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        for (std::size_t a = 0; a < d; ++a) flow += rho[p] * f[1 + a][p] * f[1 + a][p];
        heat += half_d * rho[p] * std::exp(f[B][p]);
    }
    const double shift = std::log((energy_before - flow) / heat);
    field(y, B)[0] += static_cast<double>(np) * shift;
    noise_correction_ += shift;
    noise_correction_abs_ += std::abs(shift);
    return worst;
}

// var(db) of a substep is proportional to its length and known from the state before any
// normal is drawn, so a substep that would move more than a small part of some cell's heat
// (var(ln theta) above kNoiseSplit: strong velocity gradients through the work S~ : G u~, or a
// hot cell's heat flux into a cold neighbour's corner) is split into as many equal substeps as
// bring it below, each of them checked again on its own state: the same noise in law, drawn
// in shorter pieces.
void Hydrodynamics::random_fluxes(double* y, double dt, Random& rng, int depth) const {
    constexpr double kNoiseSplit = 0.25;
    // Past 12 splits the substep is drawn whatever its variance; its own check stops the run.
    const double limit = depth >= 12 ? std::numeric_limits<double>::infinity() : kNoiseSplit;
    const double worst = random_substep(y, dt, rng, limit);
    if (worst <= limit) return; // drawn
    const int parts = static_cast<int>(std::ceil(std::min(worst / kNoiseSplit, 4096.0)));
    noise_splits_ += parts - 1;
    for (int i = 0; i < parts; ++i) random_fluxes(y, dt / parts, rng, depth + 1);
}

} // namespace granflow::continuum
