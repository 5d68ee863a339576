#include "granflow/continuum/hydrodynamics.hpp"

#include "granflow/continuum/local_terms.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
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
    // (1/V) sum over the resolved modes of k^2 f(k)^2: the point variance rate of the
    // divergence of unit white noise after truncation and filtering (the Ito terms below).
    {
        const double V = std::pow(grid_->side(), d_);
        const int hx = o_.grid / 2 + 1;
        double sum = 0.0;
        for (std::size_t s2 = 0; s2 < spec_; ++s2) {
            if (grid_->nyquist(s2)) continue;
            const int ix = static_cast<int>(s2 % static_cast<std::size_t>(hx));
            const double w = (ix == 0) ? 1.0 : 2.0;
            sum += w * grid_->k_squared(s2) * filter_[s2] * filter_[s2];
        }
        divergence_variance_ = comm.sum(sum) / V;
    }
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
    }
    if (o_.linearised) {
        linear_ = linear_coefficients(m, o_.phi0);
        linear_.zeta_star = units_.zeta_star; // the cooling switch
        if (!o_.mu_term) linear_.mu_term = 0.0;
    }
    local_.a_eta = a_eta_;
    local_.a_kappa = a_kappa_;
    local_.divergence_variance = divergence_variance_;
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

double Hydrodynamics::padded_cell_volume() const {
    const auto m = static_cast<double>(grid_->points_per_side()) * 1.5;
    return std::pow(grid_->side() / m, d_);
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
    else
        nonlinear_rhs(y, ydot);
}

// Rate of the implicit part for field f at mode s: L = -(eta~0/2) k^2 on u, -(2/d) kappa~0 k^2 on
// b.
double Hydrodynamics::implicit_rate(std::size_t f, std::size_t s) const {
    const double k2 = grid_->k_squared(s);
    if (f >= 1 && f <= static_cast<std::size_t>(d_)) return -0.5 * eta0_tilde_ * k2;
    if (f == static_cast<std::size_t>(d_ + 1) && o_.energy_equation)
        return -(2.0 / d_) * kappa0_tilde_ * k2;
    return 0.0;
}

void Hydrodynamics::implicit_rhs(const double* y, double* ydot) const {
    for (std::size_t f = 0; f < field_count(); ++f) {
        const Complex* in = field(y, f);
        Complex* out = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) out[s] = implicit_rate(f, s) * in[s];
    }
    for (std::size_t i = base_; i < n_unknowns_; ++i) ydot[i] = 0.0;
}

void Hydrodynamics::explicit_rhs(const double* y, double* ydot) const {
    rhs(y, ydot);
    for (std::size_t f = 0; f < field_count(); ++f) {
        const Complex* in = field(y, f);
        Complex* out = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) out[s] -= implicit_rate(f, s) * in[s];
    }
}

void Hydrodynamics::solve_implicit(double gamma, const double* b, double* x) const {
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
        const auto tr = m.transport(units_.n0 * rho, 1.0);
        const double eta = tr.eta * s * units_.eta_scale,
                     eta_b = tr.eta_bulk * s * units_.eta_scale;
        const double nu_long = ((2.0 - 2.0 / d_) * eta + eta_b) / (2.0 * rho);
        const double nu_b =
            o_.energy_equation ? (2.0 / d_) * tr.kappa * s * units_.kappa_scale / rho : 0.0;
        dif = std::max(dif, k2 * std::max(std::abs(nu_long - nu_u0), std::abs(nu_b - nu_b0)));
        cool = std::max(cool, 0.5 * units_.zeta_star * rho * m.chi(phi) / units_.chi0 * s);
        shock = std::max(shock, k2 * 0.5 * local_.shock_q * std::max(0.0, -div[p]));
    }
    auto inv = [](double r) { return r > 0 ? 1.0 / r : std::numeric_limits<double>::infinity(); };
    const auto& comm = communicator();
    return {inv(comm.max(adv)), inv(comm.max(dif)), inv(comm.max(cool)), inv(comm.max(shock))};
}

// The pointwise terms for padded points [p0, p0 + nb): the results overwrite the padded
// inputs (points do not interact).
template <int D, bool Noisy>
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
    if constexpr (Noisy)
        for (std::size_t q = 0; q < noise_count(); ++q) blk.noise[q] = (*noise_)[q].data() + p0;
    for (std::size_t s = 0; s < kLocalScratch; ++s)
        blk.scratch[s] = block_[worker * kScratch + s].data();
    double* work = block_[worker * kScratch + kLocalScratch].data();
    if (local_.packing_k > 0) blk.packing_work = work;
    if (local_.shock_q > 0) blk.compression = compression_.data() + p0;
    if (!local_terms<D, Noisy>(local_, blk, nb, clock, loss)) return false;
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
    if (o_.tc > 0 || o_.packing_pressure > 0) {
        const double ratio = mean_temperature_ratio(); // T_g/T_H
        if (o_.tc > 0) local_.tc_rate = tc_rate_for(o_.tc, ratio);
        // K n_max T_g in units of n0 T_H, n_max = n0 phi_max/phi0.
        if (o_.packing_pressure > 0)
            local_.packing_k = o_.packing_pressure * ratio *
                               (local_.packing_onset + local_.packing_span) / o_.phi0;
    }
    // Blocks are independent: with continuum.threads > 1 they are shared out (OpenMP), and
    // the clock and loss are summed afterwards in block order, so the result is the same
    // bit for bit for any number of threads.
    const auto blocks = static_cast<long>((np + kBlock - 1) / kBlock);
    const bool noisy = o_.fluctuating && noise_ != nullptr;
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
        // Noise-free runs get a kernel without the noise terms (it vectorises; the noisy one
        // need not).
        double& c0 = sums[0];
        double& l0 = sums[1];
        double& w0 = sums[2];
        const bool finite = noisy ? (d_ == 2 ? pointwise<2, true>(p0, nb, worker, c0, l0, w0)
                                             : pointwise<3, true>(p0, nb, worker, c0, l0, w0))
                                  : (d_ == 2 ? pointwise<2, false>(p0, nb, worker, c0, l0, w0)
                                             : pointwise<3, false>(p0, nb, worker, c0, l0, w0));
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
                field(ydot, 1 + i)[s] -= 0.5 * I * grid_->k(static_cast<int>(j), s) * flux_hat_[s];
                if (i != j)
                    field(ydot, 1 + j)[s] -=
                        0.5 * I * grid_->k(static_cast<int>(i), s) * flux_hat_[s];
            }
        }
    if (o_.energy_equation)
        for (std::size_t j = 0; j < d; ++j) {
            grid_->from_padded(pad_[G0 + j], flux_hat_);
            for (std::size_t s = 0; s < spec_; ++s)
                if (!grid_->nyquist(s))
                    field(ydot, B)[s] +=
                        (2.0 / d_) * I * grid_->k(static_cast<int>(j), s) * flux_hat_[s];
        }
    // 4. Filter.
    for (std::size_t f = 0; f < nf; ++f) {
        Complex* dst = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) dst[s] *= filter_[s];
    }
    if (!holds_scalars()) return;
    const auto points = static_cast<double>(grid_->global_padded_size());
    ydot[base_] = clock / points;
    ydot[base_ + 1] =
        o_.cooling && o_.energy_equation
            ? 0.5 * d_ * units_.zeta_star * loss / points + units_.zeta_star * y[base_ + 1]
            : 0.0;
    if (packing_on()) ydot[base_ + 2] = -packing / points + units_.zeta_star * y[base_ + 2];
}

} // namespace granflow::continuum
