#include "granflow/linear_theory.hpp"

// GCC 12 reports its own AVX-512 headers' _mm512_undefined_pd() as maybe-uninitialized at
// every inlined use inside Eigen; the values are never read.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace granflow {

LinearCoefficients linear_coefficients(const physics::GasModel& model, double phi) {
    LinearCoefficients c;
    const double T = 1.0, n = physics::number_density(model.d, phi);
    const double omega = model.collision_frequency(n, T);
    const auto tc = model.transport(n, T);
    c.d = model.d;
    c.zeta_star = model.cooling_rate(n, T) / omega;
    c.t0 = 1.0 / omega;
    c.l0 = physics::thermal_speed(T) / omega;
    c.nu_hat = tc.eta / (n * omega);
    c.nu_long = (tc.eta * (2.0 - 2.0 / model.d) + tc.eta_bulk) / (n * omega);
    c.conduction = 2.0 * tc.kappa / (model.d * n * omega);
    c.mu_term = 2.0 * tc.mu / (model.d * T * omega);
    c.p_star = model.reduced_pressure(phi);
    c.c_n = model.compressibility(phi);
    c.g_n = model.g_n(phi);
    return c;
}

LinearTheory::LinearTheory(const physics::GasModel& model, double phi)
    : model_(model), n_(physics::number_density(model.d, phi)) {
    if (!(model.alpha > 0 && model.alpha < 1))
        throw std::invalid_argument("the HCS linear theory needs 0 < alpha < 1 (alpha = " +
                                    std::to_string(model.alpha) + ")");
    c_ = linear_coefficients(model, phi);
    // The HCS rate of the model, zeta*/2: gamma0 itself at the Enskog level, gamma0 (1 + 3 a2/16)
    // with Garzo-Dufty's Sonine-corrected cooling. Scaling q with it keeps z_perp = gamma0 (1 -
    // nu_hat q^2) exact for every model.
    gamma0_ = 0.5 * c_.zeta_star;
}

double LinearTheory::shear_rate(double k) const {
    return 0.5 * c_.zeta_star - c_.nu_hat * k * k;
}

namespace {
Eigen::Matrix3cd longitudinal_matrix(double k, double l0, double c_n, double p_star, double g_n,
                                     double zeta_star, double nu_long, double conduction,
                                     double mu_term, int d) {
    using C = std::complex<double>;
    const C I(0.0, 1.0);
    const double k2 = k * k, kl = k * l0;
    Eigen::Matrix3cd M;
    M << 0.0, -I * kl, 0.0,                                                          //
        -0.5 * I * kl * c_n, 0.5 * zeta_star - nu_long * k2, -0.5 * I * kl * p_star, //
        -(zeta_star * g_n + mu_term * k2), -(2.0 / d) * p_star * I * kl,
        -(0.5 * zeta_star + conduction * k2);
    return M;
}
} // namespace

std::vector<std::complex<double>> LinearTheory::longitudinal_eigenvalues(double k) const {
    std::vector<std::complex<double>> z;
    for (const auto& m : longitudinal_modes(k)) z.push_back(m.rate);
    return z;
}

std::vector<LinearTheory::Mode> LinearTheory::longitudinal_modes(double k) const {
    const auto M = longitudinal_matrix(k, c_.l0, c_.c_n, c_.p_star, c_.g_n, c_.zeta_star,
                                       c_.nu_long, c_.conduction, c_.mu_term, model_.d);
    Eigen::ComplexEigenSolver<Eigen::Matrix3cd> solver(M, true);
    std::vector<Mode> modes(3);
    for (int i = 0; i < 3; ++i) {
        modes[static_cast<std::size_t>(i)].rate = solver.eigenvalues()[i];
        for (int r = 0; r < 3; ++r)
            modes[static_cast<std::size_t>(i)].vector[static_cast<std::size_t>(r)] =
                solver.eigenvectors()(r, i);
    }
    return modes;
}

LinearTheory::NoisySpectra LinearTheory::noisy_spectra(double k, double tau,
                                                       NoiseScale noise) const {
    using C = std::complex<double>;
    const auto& c = c_;
    const auto M = longitudinal_matrix(k, c.l0, c.c_n, c.p_star, c.g_n, c.zeta_star, c.nu_long,
                                       c.conduction, c.mu_term, model_.d);
    physics::GasModel elastic = model_;
    elastic.alpha = 1.0;
    const auto e = linear_coefficients(elastic, physics::volume_fraction(model_.d, n_));
    const auto Mel = longitudinal_matrix(k, e.l0, e.c_n, e.p_star, e.g_n, e.zeta_star, e.nu_long,
                                         e.conduction, e.mu_term, model_.d);
    Eigen::Matrix3cd Seq = Eigen::Matrix3cd::Zero();
    Seq(0, 0) = 1.0 / c.c_n;
    Seq(1, 1) = 0.5;
    Seq(2, 2) = 2.0 / model_.d;
    // The elastic Q is diagonal: the viscous (w_par) and conductive (theta) dissipation.
    const Eigen::Vector3cd scale(1.0, std::sqrt(noise.stress), std::sqrt(noise.heat));
    const Eigen::Matrix3cd Q =
        scale.asDiagonal() * (-(Mel * Seq + Seq * Mel.adjoint())) * scale.asDiagonal();
    Eigen::ComplexEigenSolver<Eigen::Matrix3cd> solver(M, true);
    const Eigen::Matrix3cd V = solver.eigenvectors(), Vi = V.inverse();
    const Eigen::Vector3cd lam = solver.eigenvalues();
    // In the eigenbasis X = V^-1 S V^-+: dX_ij/dtau = (l_i + conj l_j) X_ij + (V^-1 Q V^-+)_ij.
    const Eigen::Matrix3cd X0 = Vi * Seq * Vi.adjoint(), Qx = Vi * Q * Vi.adjoint();
    Eigen::Matrix3cd X;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            const C rate = lam[i] + std::conj(lam[j]);
            const C grow = std::exp(rate * tau);
            const C integral = std::abs(rate) * tau > 1e-12 ? (grow - 1.0) / rate : C(tau);
            X(i, j) = grow * X0(i, j) + integral * Qx(i, j);
        }
    const Eigen::Matrix3cd S = V * X * V.adjoint();
    const double z = shear_rate(k), kp2 = 0.5 * c.zeta_star / c.nu_hat;
    // dS/dtau = 2 z S + 2 nu k^2 noise.stress, S(0) = 1, with nu k^2/(-z) = k^2/(k^2 - k_perp^2).
    const double grow = std::exp(2 * z * tau);
    const double perp = std::abs(k * k - kp2) > 1e-14 * kp2
                            ? grow + noise.stress * k * k / (k * k - kp2) * (1.0 - grow)
                            : 1.0 + noise.stress * c.zeta_star * tau;
    return {S(0, 0).real() / Seq(0, 0).real(), S(1, 1).real() / Seq(1, 1).real(), perp,
            S(2, 2).real() / Seq(2, 2).real()};
}

ModeRates LinearTheory::rates_at_q(double q) const {
    const double k = q * std::sqrt(gamma0_);
    auto z = longitudinal_eigenvalues(k);
    // The heat mode is real: the largest real eigenvalue when all three are real, otherwise
    // the one real eigenvalue beside the complex (sound) pair.
    const double scale = std::max({std::abs(z[0]), std::abs(z[1]), std::abs(z[2]), 1e-300});
    auto is_real = [scale](const std::complex<double>& x) {
        return std::abs(x.imag()) < 1e-9 * scale;
    };
    const int real_count = static_cast<int>(std::count_if(z.begin(), z.end(), is_real));
    std::sort(z.begin(), z.end(), [](auto a, auto b) { return a.real() > b.real(); });
    ModeRates r{q, shear_rate(k), 0.0, {}, {}};
    if (real_count == 3) {
        r.heat = z[0].real();
        r.sound_plus = z[1];
        r.sound_minus = z[2];
    } else {
        const auto heat = std::find_if(z.begin(), z.end(), is_real);
        r.heat = heat->real();
        std::vector<std::complex<double>> pair;
        for (auto it = z.begin(); it != z.end(); ++it)
            if (it != heat) pair.push_back(*it);
        r.sound_plus = pair[0].imag() >= 0 ? pair[0] : pair[1];
        r.sound_minus = pair[0].imag() >= 0 ? pair[1] : pair[0];
    }
    return r;
}

namespace {
// Bisection for a sign change of f on [a, b], to relative 1e-13.
template <class F>
double bisect(F f, double a, double b) {
    double fa = f(a);
    for (int i = 0; i < 200 && (b - a) > 1e-13 * b; ++i) {
        const double m = 0.5 * (a + b);
        const double fm = f(m);
        if ((fm > 0) == (fa > 0)) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    return 0.5 * (a + b);
}
} // namespace

double LinearTheory::q_perp_star() const {
    auto f = [this](double q) { return rates_at_q(q).shear; };
    double hi = 1.0;
    while (f(hi) > 0) hi *= 2.0;
    return bisect(f, 0.0, hi);
}

std::optional<double> LinearTheory::q_heat_star() const {
    auto f = [this](double q) { return rates_at_q(q).heat; };
    double hi = 1e-3;
    if (f(hi) <= 0) return std::nullopt;
    while (f(hi) > 0 && hi < 1e6) hi *= 2.0;
    if (f(hi) > 0) return std::nullopt;
    return bisect(f, hi / 2.0, hi);
}

double LinearTheory::q_perp_star_closed_form() const {
    const auto tc = model_.transport(n_, 1.0);
    const double k2 = n_ * model_.cooling_rate(n_, 1.0) / (2.0 * tc.eta);
    return std::sqrt(k2 / gamma0_);
}

std::optional<double> LinearTheory::q_heat_star_closed_form() const {
    const auto tc = model_.transport(n_, 1.0);
    const double zeta = model_.cooling_rate(n_, 1.0);
    const double num = model_.d * n_ * zeta / 4.0 * (2.0 * c_.g_n * c_.p_star - c_.c_n);
    const double den = c_.c_n * tc.kappa - n_ * c_.p_star * tc.mu;
    if (!(num > 0 && den > 0)) return std::nullopt;
    return std::sqrt(num / den / gamma0_);
}

LinearTheory::Box LinearTheory::box(double L) const {
    const double km = 2.0 * std::numbers::pi / L;
    const ModeRates r = rates_at_q(km / std::sqrt(gamma0_));
    Box b{r.q, std::nullopt, std::nullopt, L * L / (64.0 * c_.nu_hat)};
    if (r.shear > 0) b.tau_perp = 1.0 / r.shear;
    if (r.heat > 0) b.tau_heat = 1.0 / r.heat;
    return b;
}

} // namespace granflow
