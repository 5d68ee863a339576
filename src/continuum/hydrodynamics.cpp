#include "granflow/continuum/hydrodynamics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace granflow::continuum {

using Complex = std::complex<double>;

Hydrodynamics::Hydrodynamics(const HydroOptions& options) : o_(options), d_(options.model.d) {
    if (d_ != 2 && d_ != 3) throw std::invalid_argument("dimension must be 2 or 3");
    const auto& m = o_.model;
    n0_ = physics::number_density(d_, o_.phi0);
    omega0_ = m.collision_frequency(n0_, 1.0);
    l0_ = physics::thermal_speed(1.0) / omega0_;
    chi0_ = m.chi(o_.phi0);
    zeta_star_ = o_.cooling ? m.cooling_rate(n0_, 1.0) / omega0_ : 0.0;
    eta_scale_ = omega0_ / n0_;
    kappa_scale_ = 1.0 / (l0_ * l0_ * n0_ * omega0_);
    mu_scale_ = 1.0 / (l0_ * l0_ * omega0_);
    const auto tc = m.transport(n0_, 1.0);
    eta0_tilde_ = tc.eta * eta_scale_;
    kappa0_tilde_ = tc.kappa * kappa_scale_;
    grid_ = std::make_unique<spectral::PeriodicGrid>(d_, o_.grid, o_.L / l0_, o_.threads);
    spec_ = grid_->spectral_size();
    n_unknowns_ = field_count() * spec_ * 2 + 2;
    filter_.assign(spec_, 1.0);
    if (o_.filter_order > 0) {
        const double kmax = grid_->k_max();
        for (std::size_t s = 0; s < spec_; ++s)
            filter_[s] =
                std::exp(-36.0 * std::pow(std::sqrt(grid_->k_squared(s)) / kmax, o_.filter_order));
    }
    const std::size_t nfields = field_count();
    spec_work_.assign(nfields * (1 + d_) + 8, grid_->spectral_field());
    pad_.assign(nfields * (1 + d_), spectral::RealField(grid_->padded_fft().real_size()));
    out_.assign(nfields + d_ * (d_ + 1) / 2 + d_,
                spectral::RealField(grid_->padded_fft().real_size()));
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
    return m / static_cast<double>(rho.size());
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
        p[static_cast<std::size_t>(i)] = s / static_cast<double>(rho.size());
    }
    return p;
}

void Hydrodynamics::project(double* state, double mass_target,
                            const std::vector<double>& momentum_target) const {
    // The k = 0 coefficient is the sum over the n^d points (FFTW's convention).
    const double points = static_cast<double>(grid_->real_size());
    const auto rho = density(state);
    double m = 0.0;
    for (double x : rho) m += x;
    m /= static_cast<double>(rho.size());
    // Shifting a by ln(s) multiplies the density, hence the momentum, by s.
    const double s = mass_target / m;
    field(state, 0)[0] += points * std::log(s);
    const auto p = scaled_momentum(state, rho);
    for (int i = 0; i < d_; ++i)
        field(state, static_cast<std::size_t>(1 + i))[0] +=
            points *
            (momentum_target[static_cast<std::size_t>(i)] - s * p[static_cast<std::size_t>(i)]) /
            mass_target;
}

void Hydrodynamics::rhs(const double* y, double* ydot) const {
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
    ydot[n_unknowns_ - 2] = 0.0;
    ydot[n_unknowns_ - 1] = 0.0;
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
    x[n_unknowns_ - 2] = b[n_unknowns_ - 2];
    x[n_unknowns_ - 1] = b[n_unknowns_ - 1];
}

void Hydrodynamics::linear_rhs(const double* y, double* ydot) const {
    const auto& m = o_.model;
    const auto tc = m.transport(n0_, 1.0);
    const double p_star = m.reduced_pressure(o_.phi0), c_n = m.compressibility(o_.phi0);
    const double g_n = m.g_n(o_.phi0);
    const double eta_b = tc.eta_bulk * eta_scale_;
    const double mu0 = o_.mu_term ? tc.mu * mu_scale_ : 0.0;
    const Complex I(0.0, 1.0);
    const Complex* a = field(y, 0);
    const Complex* b = field(y, static_cast<std::size_t>(d_ + 1));
    Complex* da = field(ydot, 0);
    Complex* db = field(ydot, static_cast<std::size_t>(d_ + 1));
    for (std::size_t s = 0; s < spec_; ++s) {
        const double k2 = grid_->k_squared(s);
        Complex kdotu = 0.0;
        for (int j = 0; j < d_; ++j) kdotu += grid_->k(j, s) * field(y, 1 + j)[s];
        da[s] = -I * kdotu;
        for (int i = 0; i < d_; ++i) {
            const double ki = grid_->k(i, s);
            const Complex ui = field(y, 1 + i)[s];
            field(ydot, 1 + i)[s] = 0.5 * zeta_star_ * ui - 0.5 * eta0_tilde_ * k2 * ui -
                                    0.5 * (eta0_tilde_ * (1.0 - 2.0 / d_) + eta_b) * ki * kdotu -
                                    0.5 * I * ki * (c_n * a[s] + p_star * b[s]);
        }
        db[s] = o_.energy_equation ? -(2.0 / d_) * p_star * I * kdotu -
                                         (zeta_star_ * g_n + (2.0 / d_) * mu0 * k2) * a[s] -
                                         (0.5 * zeta_star_ + (2.0 / d_) * kappa0_tilde_ * k2) * b[s]
                                   : Complex(0.0);
        for (std::size_t f = 0; f < field_count(); ++f) {
            if (grid_->nyquist(s)) field(ydot, f)[s] = 0.0;
        }
    }
    ydot[n_unknowns_ - 2] = 1.0; // tau = tau_H at linear order
    ydot[n_unknowns_ - 1] = 0.0; // no energy bookkeeping for the linearised equations
}

void Hydrodynamics::nonlinear_rhs(const double* y, double* ydot) const {
    const auto& m = o_.model;
    const std::size_t nf = field_count(), d = static_cast<std::size_t>(d_);
    const std::size_t B = d + 1; // index of b
    // 1. Fields and their gradients onto the padded grid: pad_[f*(d+1)] = field f,
    //    pad_[f*(d+1) + 1 + j] = d_j field f.
    for (std::size_t f = 0; f < nf; ++f) {
        auto& sf = spec_work_[0];
        sf.assign(field(y, f), field(y, f) + spec_);
        grid_->to_padded(sf, pad_[f * (d + 1)]);
        for (std::size_t j = 0; j < d; ++j) {
            grid_->derivative(sf, static_cast<int>(j), spec_work_[1]);
            grid_->to_padded(spec_work_[1], pad_[f * (d + 1) + 1 + j]);
        }
    }
    auto value = [&](std::size_t f, std::size_t p) { return pad_[f * (d + 1)][p]; };
    auto grad = [&](std::size_t f, std::size_t j, std::size_t p) {
        return pad_[f * (d + 1) + 1 + j][p];
    };

    // 2. Pointwise terms on the padded grid. out_: [0..nf) tendencies, then F_ij (i <= j), G_j.
    const std::size_t np = pad_[0].size();
    const std::size_t F0 = nf, G0 = nf + d * (d + 1) / 2;
    double clock = 0.0, loss = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        const double a = value(0, p), b = value(B, p);
        const double rho = std::exp(a), theta = std::exp(b);
        const double inv_rho = 1.0 / rho, inv_rho_theta = inv_rho / theta;
        if (!std::isfinite(rho) || !std::isfinite(theta))
            throw std::runtime_error("non-finite density or temperature in the right-hand side");
        const double phi = o_.phi0 * rho;
        const auto local = m.local(phi);
        const double chi = local.chi, p_star = local.p_star;
        const auto& tc = local.transport;
        const double sq = std::sqrt(theta);
        const double eta = tc.eta * sq * eta_scale_, eta_b = tc.eta_bulk * sq * eta_scale_;
        const double kappa = tc.kappa * sq * kappa_scale_;
        const double mu = o_.mu_term ? tc.mu * theta * sq * mu_scale_ : 0.0;
        double u[3] = {0, 0, 0}, G[3][3] = {{0}}, div = 0.0;
        for (std::size_t i = 0; i < d; ++i) {
            u[i] = value(1 + i, p);
            for (std::size_t j = 0; j < d; ++j) G[j][i] = grad(1 + i, j, p); // G[j][i] = d_j u_i
            div += G[i][i];
        }
        double S[3][3], SS = 0.0;
        for (std::size_t i = 0; i < d; ++i)
            for (std::size_t j = 0; j < d; ++j) {
                S[i][j] = G[i][j] + G[j][i] - (i == j ? 2.0 / d_ * div : 0.0);
                SS += S[i][j] * S[i][j];
            }
        // Continuity.
        double adv_a = 0.0, adv_b = 0.0;
        for (std::size_t j = 0; j < d; ++j) {
            adv_a += u[j] * grad(0, j, p);
            adv_b += u[j] * grad(B, j, p);
        }
        out_[0][p] = -adv_a - div;
        // Stress over density, F = Pi/rho.
        std::size_t c = 0;
        double F[3][3];
        for (std::size_t i = 0; i < d; ++i)
            for (std::size_t j = i; j < d; ++j, ++c) {
                const double Pi =
                    (i == j ? rho * theta * p_star - eta_b * div : 0.0) - eta * S[i][j];
                F[i][j] = F[j][i] = Pi * inv_rho;
                out_[F0 + c][p] = F[i][j];
            }
        // Momentum, pointwise part.
        for (std::size_t i = 0; i < d; ++i) {
            double adv = 0.0, fa = 0.0;
            for (std::size_t j = 0; j < d; ++j) {
                adv += u[j] * G[j][i];
                fa += F[i][j] * grad(0, j, p);
            }
            out_[1 + i][p] = -adv + 0.5 * zeta_star_ * u[i] - 0.5 * fa;
        }
        // Energy, pointwise part, and the heat flux over (rho theta).
        if (o_.energy_equation) {
            double rb = -adv_b - (2.0 / d_) * p_star * div;
            if (o_.cooling) rb += zeta_star_ * (1.0 - rho * (chi / chi0_) * sq);
            if (o_.viscous_heating)
                rb += (2.0 / d_) * (0.5 * eta * SS + eta_b * div * div) * inv_rho_theta;
            double gdot = 0.0;
            for (std::size_t j = 0; j < d; ++j) {
                const double Gj = kappa * inv_rho * grad(B, j, p) + mu / theta * grad(0, j, p);
                out_[G0 + j][p] = Gj;
                gdot += Gj * (grad(0, j, p) + grad(B, j, p));
            }
            out_[B][p] = rb + (2.0 / d_) * gdot;
        } else {
            out_[B][p] = 0.0;
            for (std::size_t j = 0; j < d; ++j) out_[G0 + j][p] = 0.0;
        }
        clock += rho * (chi / chi0_) * sq;
        loss += rho * rho * theta * sq * (chi / chi0_);
    }

    // 3. Back to the n-grid (truncation), then the flux divergences in spectral space.
    for (std::size_t f = 0; f < nf; ++f) {
        grid_->from_padded(out_[f], spec_work_[2]);
        Complex* dst = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) dst[s] = spec_work_[2][s];
    }
    const Complex I(0.0, 1.0);
    std::size_t c = 0;
    for (std::size_t i = 0; i < d; ++i)
        for (std::size_t j = i; j < d; ++j, ++c) {
            grid_->from_padded(out_[F0 + c], spec_work_[3]);
            for (std::size_t s = 0; s < spec_; ++s) {
                if (grid_->nyquist(s)) continue;
                // -1/2 d_j F_ij into u_i, and (symmetric) -1/2 d_i F_ij into u_j.
                field(ydot, 1 + i)[s] -=
                    0.5 * I * grid_->k(static_cast<int>(j), s) * spec_work_[3][s];
                if (i != j)
                    field(ydot, 1 + j)[s] -=
                        0.5 * I * grid_->k(static_cast<int>(i), s) * spec_work_[3][s];
            }
        }
    if (o_.energy_equation)
        for (std::size_t j = 0; j < d; ++j) {
            grid_->from_padded(out_[G0 + j], spec_work_[3]);
            for (std::size_t s = 0; s < spec_; ++s)
                if (!grid_->nyquist(s))
                    field(ydot, B)[s] +=
                        (2.0 / d_) * I * grid_->k(static_cast<int>(j), s) * spec_work_[3][s];
        }
    // 4. Filter.
    for (std::size_t f = 0; f < nf; ++f) {
        Complex* dst = field(ydot, f);
        for (std::size_t s = 0; s < spec_; ++s) dst[s] *= filter_[s];
    }
    ydot[n_unknowns_ - 2] = clock / static_cast<double>(np);
    ydot[n_unknowns_ - 1] = o_.cooling && o_.energy_equation
                                ? 0.5 * d_ * zeta_star_ * loss / static_cast<double>(np) +
                                      zeta_star_ * y[n_unknowns_ - 1]
                                : 0.0;
}

} // namespace granflow::continuum
