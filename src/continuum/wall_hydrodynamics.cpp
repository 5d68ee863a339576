#include "granflow/continuum/wall_hydrodynamics.hpp"

#include "granflow/physics/kinetic_theory.hpp"

// GCC 12 reports its own AVX-512 headers' _mm512_undefined_pd() as maybe-uninitialized at
// every inlined use inside Eigen; the values are never read (as in linear_theory.cpp).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>
#include <string>

namespace granflow::continuum {

namespace {
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstRowMap = Eigen::Map<const RowMatrix>;
using ConstFieldMap = Eigen::Map<const Eigen::MatrixXd>; // nx x ny, x fastest
using FieldMap = Eigen::Map<Eigen::MatrixXd>;
constexpr std::size_t kA = 0, kUx = 1, kUy = 2, kB = 3; // fields
// Work arrays: d_x, d_y of a, ux, uy, b (8); tendencies (4); F_xx, F_xy, F_yy; G_x, G_y;
// the pointwise terms' scratch (11); two temporaries.
constexpr std::size_t kGrad = 0, kOut = 8, kFlux = 12, kHeat = 15, kScratch = 17, kTmp = 28,
                      kWorkArrays = 30;
} // namespace

WallHydrodynamics::WallHydrodynamics(const WallHydroOptions& options) : o_(options) {
    const auto& m = o_.model;
    if (m.d != 2)
        throw std::invalid_argument(
            "walls in the continuum are 2D only so far (dimension = " + std::to_string(m.d) + ")");
    if (!o_.walls.any()) throw std::invalid_argument("WallHydrodynamics needs walls");
    n0_ = physics::number_density(2, o_.phi0);
    omega0_ = m.collision_frequency(n0_, 1.0);
    l0_ = physics::thermal_speed(1.0) / omega0_;
    hcs_ = !o_.walls.any_thermal();
    zeta_star_ = o_.cooling ? m.cooling_rate(n0_, 1.0) / omega0_ : 0.0;
    const double length = o_.L / l0_;
    for (int k = 0; k < 2; ++k)
        axis_[static_cast<std::size_t>(k)] =
            o_.walls.axes[static_cast<std::size_t>(k)]
                ? spectral::CollocationAxis::chebyshev(o_.grid[static_cast<std::size_t>(k)], length,
                                                       o_.filter_order)
                : spectral::CollocationAxis::fourier(o_.grid[static_cast<std::size_t>(k)], length,
                                                     o_.filter_order);
    nx_ = static_cast<std::size_t>(axis_[0].n);
    ny_ = static_cast<std::size_t>(axis_[1].n);
    np_ = nx_ * ny_;
    volume_ = length * length;
    for (std::size_t w = 0; w < 4; ++w)
        wall_b_[w] = o_.walls.thermal(w) ? std::log(o_.walls.temperature[w]) : 0.0;

    local_.model = m;
    local_.transport = m.transport_constants();
    local_.phi0 = o_.phi0;
    local_.chi0 = m.chi(o_.phi0);
    local_.zeta_star = zeta_star_;
    local_.eta_scale = omega0_ / n0_;
    local_.kappa_scale = 1.0 / (l0_ * l0_ * n0_ * omega0_);
    local_.mu_scale = o_.mu_term ? 1.0 / (l0_ * l0_ * omega0_) : 0.0;
    local_.viscous_heating = o_.viscous_heating;
    local_.energy_equation = o_.energy_equation;
    local_.hcs = hcs_ ? 1.0 : 0.0;

    wxy_.resize(np_);
    for (std::size_t j = 0; j < ny_; ++j)
        for (std::size_t i = 0; i < nx_; ++i)
            wxy_[i + nx_ * j] = axis_[0].weight[i] * axis_[1].weight[j];
    work_.assign(kWorkArrays, std::vector<double>(np_, 0.0));
    // Values the walls fix (of ux, uy, b; NaN where free): at x walls (i = 0: wall 0,
    // i = nx - 1: wall 1) ux = 0, and at thermal ones b = b_w and, without slip, uy = 0;
    // likewise across y (walls 2, 3) with the velocity components swapped.
    fixed_.assign(3 * np_, std::nan(""));
    auto fix = [&](std::size_t f, std::size_t p, double v) { fixed_[(f - 1) * np_ + p] = v; };
    for (int axis = 0; axis < 2; ++axis) {
        if (!axis_[static_cast<std::size_t>(axis)].walls()) continue;
        const std::size_t normal = axis == 0 ? kUx : kUy, tangential = axis == 0 ? kUy : kUx;
        const std::size_t along = axis == 0 ? ny_ : nx_, last = (axis == 0 ? nx_ : ny_) - 1;
        for (std::size_t side = 0; side < 2; ++side) {
            const std::size_t w = 2 * static_cast<std::size_t>(axis) + side;
            const std::size_t line = side == 0 ? 0 : last;
            for (std::size_t t = 0; t < along; ++t) {
                const std::size_t p = axis == 0 ? line + nx_ * t : t + nx_ * line;
                fix(normal, p, 0.0);
                if (o_.walls.thermal(w)) {
                    if (!o_.walls.slip) fix(tangential, p, 0.0);
                    fix(kB, p, wall_b_[w]);
                }
            }
        }
    }
}

void WallHydrodynamics::dx(const double* in, double* out) const {
    const auto n = static_cast<Eigen::Index>(nx_), m = static_cast<Eigen::Index>(ny_);
    FieldMap(out, n, m).noalias() = ConstRowMap(axis_[0].D.data(), n, n) * ConstFieldMap(in, n, m);
}

void WallHydrodynamics::dy(const double* in, double* out) const {
    const auto n = static_cast<Eigen::Index>(nx_), m = static_cast<Eigen::Index>(ny_);
    FieldMap(out, n, m).noalias() =
        ConstFieldMap(in, n, m) * ConstRowMap(axis_[1].D.data(), m, m).transpose();
}

void WallHydrodynamics::filter(double* inout, double* tmp) const {
    if (o_.filter_order <= 0) return;
    const auto n = static_cast<Eigen::Index>(nx_), m = static_cast<Eigen::Index>(ny_);
    FieldMap(tmp, n, m).noalias() =
        ConstRowMap(axis_[0].filter.data(), n, n) * ConstFieldMap(inout, n, m);
    FieldMap(inout, n, m).noalias() =
        ConstFieldMap(tmp, n, m) * ConstRowMap(axis_[1].filter.data(), m, m).transpose();
}

std::vector<double> WallHydrodynamics::rest_state() const {
    std::vector<double> y(size(), 0.0);
    double* b = field(y.data(), kB);
    for (std::size_t j = 0; j < ny_; ++j)
        for (std::size_t i = 0; i < nx_; ++i) {
            // b linear between the thermal walls of each axis (or a single one's value).
            double sum = 0.0, count = 0.0;
            for (int k = 0; k < 2; ++k) {
                if (!axis_[static_cast<std::size_t>(k)].walls()) continue;
                const auto& ax = axis_[static_cast<std::size_t>(k)];
                const double s = ax.x[k == 0 ? i : j] / ax.length;
                const std::size_t w0 = 2 * static_cast<std::size_t>(k), w1 = w0 + 1;
                const bool t0 = o_.walls.thermal(w0), t1 = o_.walls.thermal(w1);
                if (t0 && t1) {
                    sum += (1 - s) * wall_b_[w0] + s * wall_b_[w1];
                    count += 1;
                } else if (t0 || t1) {
                    sum += t0 ? wall_b_[w0] : wall_b_[w1];
                    count += 1;
                }
            }
            b[i + nx_ * j] = count > 0 ? sum / count : 0.0;
        }
    impose_walls(y.data());
    return y;
}

void WallHydrodynamics::impose_walls(double* y) const {
    for (std::size_t q = 0; q < fixed_.size(); ++q)
        if (!std::isnan(fixed_[q])) y[np_ + q] = fixed_[q];
}

void WallHydrodynamics::rhs(const double* y, double* ydot) const {
    ++evaluations_;
    auto W = [this](std::size_t k) { return work_[k].data(); };
    // 1. Gradients at the points: W[kGrad + 2f] = d_x field f, W[kGrad + 2f + 1] = d_y.
    for (std::size_t f = 0; f < 4; ++f) {
        dx(field(y, f), W(kGrad + 2 * f));
        dy(field(y, f), W(kGrad + 2 * f + 1));
    }
    // 2. Neumann conditions, in the gradients the pointwise terms see: at a specular wall the
    // normal gradients of a, b and the tangential velocity vanish; at a slipping thermal wall
    // that of the tangential velocity.
    auto zero_normal_gradient = [&](int axis, std::size_t line, std::size_t f) {
        double* g = W(kGrad + 2 * f + static_cast<std::size_t>(axis));
        if (axis == 0)
            for (std::size_t j = 0; j < ny_; ++j) g[line + nx_ * j] = 0.0;
        else
            for (std::size_t i = 0; i < nx_; ++i) g[i + nx_ * line] = 0.0;
    };
    for (int axis = 0; axis < 2; ++axis) {
        if (!axis_[static_cast<std::size_t>(axis)].walls()) continue;
        const std::size_t last = (axis == 0 ? nx_ : ny_) - 1;
        const std::size_t tangential = axis == 0 ? kUy : kUx;
        for (std::size_t side = 0; side < 2; ++side) {
            const std::size_t line = side == 0 ? 0 : last;
            const bool thermal = o_.walls.thermal(2 * static_cast<std::size_t>(axis) + side);
            if (!thermal) {
                zero_normal_gradient(axis, line, kA);
                zero_normal_gradient(axis, line, kB);
            }
            if (!thermal || o_.walls.slip) zero_normal_gradient(axis, line, tangential);
        }
    }
    // 3. Pointwise terms, all points in one block.
    LocalBlock<2> blk;
    for (std::size_t f = 0; f < 4; ++f) {
        blk.in[f] = field(y, f);
        blk.grad[f][0] = W(kGrad + 2 * f);
        blk.grad[f][1] = W(kGrad + 2 * f + 1);
        blk.out[f] = W(kOut + f);
    }
    for (std::size_t c = 0; c < 3; ++c) blk.F[c] = W(kFlux + c);
    for (std::size_t j = 0; j < 2; ++j) blk.G[j] = W(kHeat + j);
    for (std::size_t s = 0; s < 11; ++s) blk.scratch[s] = W(kScratch + s);
    double clock_sum = 0.0, loss_sum = 0.0;
    if (!local_terms<2, false>(local_, blk, np_, clock_sum, loss_sum))
        throw std::runtime_error("non-finite density or temperature in the right-hand side");
    // 4. Flux divergences: -1/2 d_j F_ij into u_i, (2/d) d_j G_j into b.
    double* t0 = W(kTmp);
    double* t1 = W(kTmp + 1);
    auto add = [&](double* out, double c, const double* gx_src, const double* gy_src) {
        if (gx_src) dx(gx_src, t0);
        if (gy_src) dy(gy_src, t1);
        for (std::size_t p = 0; p < np_; ++p)
            out[p] += c * ((gx_src ? t0[p] : 0.0) + (gy_src ? t1[p] : 0.0));
    };
    add(W(kOut + kUx), -0.5, W(kFlux + 0), W(kFlux + 1));
    add(W(kOut + kUy), -0.5, W(kFlux + 1), W(kFlux + 2));
    if (o_.energy_equation) add(W(kOut + kB), 1.0, W(kHeat + 0), W(kHeat + 1)); // 2/d = 1
    // 5. Filter, then the fixed boundary values keep a zero tendency.
    for (std::size_t f = 0; f < 4; ++f) {
        filter(W(kOut + f), t0);
        std::copy(work_[kOut + f].begin(), work_[kOut + f].end(), ydot + f * np_);
    }
    for (std::size_t q = 0; q < fixed_.size(); ++q)
        if (!std::isnan(fixed_[q])) ydot[np_ + q] = 0.0;
    // 6. Clock, dissipation, walls' heat (quadrature means over the volume).
    const double* clock_p = W(kScratch + 9);
    const double* loss_p = W(kScratch + 10);
    double clock = 0.0, loss = 0.0;
    for (std::size_t p = 0; p < np_; ++p) {
        clock += wxy_[p] * clock_p[p];
        loss += wxy_[p] * loss_p[p];
    }
    clock /= volume_;
    loss /= volume_;
    // Heat into the gas: the flux rho theta G through each wall, outward normal counted.
    double heat = 0.0;
    if (o_.energy_equation) {
        const double* a = field(y, kA);
        const double* b = field(y, kB);
        auto rt = [&](std::size_t p) { return std::exp(a[p] + b[p]); };
        const double* gx = W(kHeat + 0);
        const double* gy = W(kHeat + 1);
        if (axis_[0].walls())
            for (std::size_t j = 0; j < ny_; ++j) {
                const std::size_t p0 = nx_ * j, p1 = nx_ - 1 + nx_ * j;
                heat += axis_[1].weight[j] * (rt(p1) * gx[p1] - rt(p0) * gx[p0]);
            }
        if (axis_[1].walls())
            for (std::size_t i = 0; i < nx_; ++i) {
                const std::size_t p0 = i, p1 = i + nx_ * (ny_ - 1);
                heat += axis_[0].weight[i] * (rt(p1) * gy[p1] - rt(p0) * gy[p0]);
            }
        heat /= volume_;
    }
    ydot[4 * np_] = clock;
    ydot[4 * np_ + 1] =
        o_.cooling && o_.energy_equation
            ? 0.5 * 2 * zeta_star_ * loss + (hcs_ ? zeta_star_ * y[4 * np_ + 1] : 0.0)
            : 0.0;
    ydot[4 * np_ + 2] = heat;
}

double WallHydrodynamics::mean(const std::vector<double>& v) const {
    double s = 0.0;
    for (std::size_t p = 0; p < np_; ++p) s += wxy_[p] * v[p];
    return s / volume_;
}

double WallHydrodynamics::mass(const double* y) const {
    const double* a = field(y, kA);
    double s = 0.0;
    for (std::size_t p = 0; p < np_; ++p) s += wxy_[p] * std::exp(a[p]);
    return s / volume_;
}

void WallHydrodynamics::energy(const double* y, double& thermal, double& flow) const {
    const double* a = field(y, kA);
    const double* ux = field(y, kUx);
    const double* uy = field(y, kUy);
    const double* b = field(y, kB);
    thermal = flow = 0.0;
    for (std::size_t p = 0; p < np_; ++p) {
        const double rho = std::exp(a[p]);
        thermal += wxy_[p] * rho * std::exp(b[p]);               // (d/2) rho theta, d = 2
        flow += wxy_[p] * rho * (ux[p] * ux[p] + uy[p] * uy[p]); // (1/2) rho u^2 v0^2
    }
    thermal /= volume_;
    flow /= volume_;
}

std::array<double, 2> WallHydrodynamics::momentum(const double* y) const {
    const double* a = field(y, kA);
    std::array<double, 2> g{};
    for (std::size_t k = 0; k < 2; ++k) {
        const double* u = field(y, 1 + k);
        for (std::size_t p = 0; p < np_; ++p) g[k] += wxy_[p] * std::exp(a[p]) * u[p];
        g[k] /= volume_;
    }
    return g;
}

void WallHydrodynamics::project(double* y, double mass_target) const {
    const double shift = std::log(mass_target / mass(y));
    double* a = field(y, kA);
    for (std::size_t p = 0; p < np_; ++p) a[p] += shift;
}

} // namespace granflow::continuum
