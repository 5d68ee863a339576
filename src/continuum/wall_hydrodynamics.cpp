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
constexpr double kPi = 3.14159265358979323846;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstRowMap = Eigen::Map<const RowMatrix>;
using ConstFieldMap = Eigen::Map<const Eigen::MatrixXd>; // nx x ny, x fastest
using FieldMap = Eigen::Map<Eigen::MatrixXd>;
constexpr std::size_t kA = 0, kUx = 1, kUy = 2, kB = 3; // fields
// Work arrays: d_x, d_y of a, ux, uy, b (8); tendencies (4); F_xx, F_xy, F_yy; G_x, G_y;
// the pointwise terms' scratch (11); two temporaries; a tendency before the filter and the
// energy weights of rho and heat (filter_energy).
constexpr std::size_t kGrad = 0, kOut = 8, kFlux = 12, kHeat = 15, kScratch = 17, kTmp = 28,
                      kUnfiltered = 30, kRho = 31, kRhoTheta = 32, kWorkArrays = 33;
} // namespace

WallHydrodynamics::WallHydrodynamics(const WallHydroOptions& options) : o_(options) {
    const auto& m = o_.model;
    if (m.d != 2)
        throw std::invalid_argument(
            "walls in the continuum are 2D only so far (dimension = " + std::to_string(m.d) + ")");
    if (!o_.walls.any()) throw std::invalid_argument("WallHydrodynamics needs walls");
    units_ = reduced_units(m, o_.phi0, o_.cooling);
    hcs_ = !o_.walls.any_thermal();
    const double length = o_.L / units_.l0;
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

    local_ = local_constants(o_, units_, hcs_ ? 1.0 : 0.0);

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
                    if (!o_.walls.temperature_jump) fix(kB, p, wall_b_[w]);
                }
            }
        }
    }
    build_implicit();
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
            } else if (o_.walls.temperature_jump) {
                jump_gradient(y, axis, side, W(kGrad + 2 * kB + static_cast<std::size_t>(axis)));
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
    for (std::size_t s = 0; s < kLocalScratch; ++s) blk.scratch[s] = W(kScratch + s);
    if (o_.tc > 0) {
        // T_g/T_ref (quadrature means), for the TC model's duration in mean free times.
        const double* a = field(y, kA);
        const double* ux = field(y, kUx);
        const double* uy = field(y, kUy);
        const double* b = field(y, kB);
        double mass = 0.0, energy = 0.0;
        for (std::size_t p = 0; p < np_; ++p) {
            const double rho = wxy_[p] * std::exp(a[p]);
            mass += rho;
            energy += rho * (std::exp(b[p]) + ux[p] * ux[p] + uy[p] * uy[p]); // 2/d = 1
        }
        local_.tc_rate = tc_rate_for(o_.tc, energy / mass);
    }
    double clock_sum = 0.0, loss_sum = 0.0;
    if (!local_terms<2>(local_, blk, np_, clock_sum, loss_sum))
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
    // 5. Filter, then the fixed boundary values keep a zero tendency. What the filter changes
    // at the free points moves the energy E = <rho (theta + u~^2)> (energy()) at the rate
    // P_f = <E a'_r + 2 rho u~.u~'_r + rho theta b'_r>, q'_r the filtered minus the unfiltered
    // tendency: booked as filter_energy.
    double filter_rate = 0.0;
    const bool filtered = o_.filter_order > 0;
    const double* ux = field(y, kUx);
    const double* uy = field(y, kUy);
    double* rho = W(kRho);
    double* rho_theta = W(kRhoTheta);
    if (filtered)
        for (std::size_t p = 0; p < np_; ++p) {
            rho[p] = std::exp(field(y, kA)[p]);
            rho_theta[p] = rho[p] * std::exp(field(y, kB)[p]);
        }
    for (std::size_t f = 0; f < 4; ++f) {
        double* out = W(kOut + f);
        if (filtered) {
            double* before = W(kUnfiltered);
            std::copy(out, out + np_, before);
            filter(out, t0);
            const double* u = f == kUx ? ux : uy;
            const double* fixed = f == kA ? nullptr : fixed_.data() + (f - 1) * np_;
            for (std::size_t p = 0; p < np_; ++p) {
                if (fixed && !std::isnan(fixed[p])) continue; // its tendency is 0 regardless
                const double weight = f == kA
                                          ? rho_theta[p] + rho[p] * (ux[p] * ux[p] + uy[p] * uy[p])
                                      : f == kB ? rho_theta[p]
                                                : 2.0 * rho[p] * u[p];
                filter_rate += wxy_[p] * weight * (out[p] - before[p]);
            }
        }
        std::copy(out, out + np_, ydot + f * np_);
    }
    filter_rate /= volume_;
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
            ? 0.5 * 2 * units_.zeta_star * loss + (hcs_ ? units_.zeta_star * y[4 * np_ + 1] : 0.0)
            : 0.0;
    ydot[4 * np_ + 2] = heat;
    ydot[4 * np_ + 3] = -filter_rate + (hcs_ ? units_.zeta_star * y[4 * np_ + 3] : 0.0);
}

// Maxwell-Smoluchowski jump with full accommodation, T - T_w = zeta_T dT/dn (n the inward
// normal), zeta_T = [2 gamma/(gamma + 1)] kappa sqrt(pi T/(2m))/(c_p p) with gamma = (d+2)/d,
// c_p = (d+2)/2 (the classical 15/8 mean free paths for dilute hard spheres). With Enskog's
// kappa(n, T) = kappa(n, 1) sqrt(T) and p = n T p*, zeta_T = 2 sqrt(pi/2) kappa(n, 1)/((d+1) n
// p*) does not depend on T. Imposed as the normal gradient of b the pointwise terms see.
double WallHydrodynamics::jump_length(double rho) const {
    const double n = units_.n0 * rho, phi = o_.phi0 * rho;
    return 2.0 * std::sqrt(kPi / 2.0) * o_.model.transport(n, 1.0).kappa /
           (3.0 * n * o_.model.reduced_pressure(phi)); // d = 2, in sigma
}

void WallHydrodynamics::jump_gradient(const double* y, int axis, std::size_t side,
                                      double* grad_b) const {
    const std::size_t w = 2 * static_cast<std::size_t>(axis) + side;
    const double* a = field(y, kA);
    const double* b = field(y, kB);
    const std::size_t along = axis == 0 ? ny_ : nx_, last = (axis == 0 ? nx_ : ny_) - 1;
    const std::size_t line = side == 0 ? 0 : last;
    const double inward = side == 0 ? 1.0 : -1.0;
    const double tw = o_.walls.temperature[w];
    for (std::size_t t = 0; t < along; ++t) {
        const std::size_t p = axis == 0 ? line + nx_ * t : t + nx_ * line;
        const double theta = std::exp(b[p]);
        // d b/dx~ = l0 (dT/dx)/T with dT/dn = (T - T_w)/zeta_T.
        grad_b[p] = inward * units_.l0 * (theta - tw) / (jump_length(std::exp(a[p])) * theta);
    }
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

// ---- ImEx: the implicit diffusion and its direct solve -------------------------------------

struct WallHydrodynamics::Implicit {
    struct Axis {
        Eigen::MatrixXd A;               // full second-derivative operator with the conditions
        std::vector<Eigen::Index> free;  // points of this axis in the implicit solve
        std::vector<Eigen::Index> fixed; // rows of zeros: fixed values, or explicit only
        // Complex Schur form of A[free, free] = Q T Q^H: orthogonal (well conditioned) even
        // where the operator is defective (the Neumann-type D Z D has a double zero).
        Eigen::MatrixXcd Q, T;
    };
    std::array<std::array<Axis, 2>, 3> op; // fields ux, uy, b; axes x, y
    std::array<double, 3> c{};             // coefficients c_u, c_u, c_b
};

void WallHydrodynamics::build_implicit(const double* y) {
    if (!implicit_) implicit_ = std::make_shared<Implicit>();
    for (std::size_t f = 1; f < 4; ++f) {
        for (int k = 0; k < 2; ++k) {
            // The b operators of jump walls depend on the state (zeta_T at the wall); the
            // others are built once.
            const bool robin =
                f == kB && o_.walls.temperature_jump && axis_[static_cast<std::size_t>(k)].walls();
            if (y && !robin) continue;
            const auto& ax = axis_[static_cast<std::size_t>(k)];
            const auto n = static_cast<Eigen::Index>(ax.n);
            const Eigen::MatrixXd D = ConstRowMap(ax.D.data(), n, n);
            Eigen::VectorXd z = Eigen::VectorXd::Ones(n); // 0: wall gradient zeroed
            Eigen::VectorXd r = Eigen::VectorXd::Zero(n); // Robin: wall gradient r b
            auto& op = implicit_->op[f - 1][static_cast<std::size_t>(k)];
            std::vector<bool> fixed(static_cast<std::size_t>(n), false);
            if (ax.walls()) {
                const std::size_t normal = k == 0 ? kUx : kUy;
                for (std::size_t side = 0; side < 2; ++side) {
                    const std::size_t w = 2 * static_cast<std::size_t>(k) + side;
                    const Eigen::Index i = side == 0 ? 0 : n - 1;
                    const bool thermal = o_.walls.thermal(w);
                    bool is_fixed = false;
                    if (f == normal)
                        is_fixed = true;
                    else if (f == kB)
                        is_fixed = thermal && !o_.walls.temperature_jump;
                    else
                        is_fixed = thermal && !o_.walls.slip; // tangential
                    fixed[static_cast<std::size_t>(i)] = is_fixed;
                    if (!is_fixed) z(i) = 0.0; // Neumann-type (specular, slip, jump)
                    if (f == kB && thermal && o_.walls.temperature_jump) {
                        // The jump's gradient inward l0 (1 - e^{b_w - b})/zeta_T, linearised
                        // about b_w: its linear part (l0/zeta_T) b is implicit, the rest
                        // explicit. zeta_T at the wall's mean density (n0 before a state).
                        double zeta = 0.0;
                        const std::size_t along = k == 0 ? ny_ : nx_;
                        for (std::size_t t = 0; t < along; ++t) {
                            const std::size_t p = k == 0 ? static_cast<std::size_t>(i) + nx_ * t
                                                         : t + nx_ * static_cast<std::size_t>(i);
                            const double rho = y ? std::exp(field(y, kA)[p]) : 1.0;
                            zeta += jump_length(rho) / static_cast<double>(along);
                        }
                        r(i) = (side == 0 ? 1.0 : -1.0) * units_.l0 / zeta;
                    }
                }
            }
            op.A = D * (z.asDiagonal() * D + Eigen::MatrixXd(r.asDiagonal()));
            op.free.clear();
            op.fixed.clear();
            for (Eigen::Index i = 0; i < n; ++i) {
                if (fixed[static_cast<std::size_t>(i)]) {
                    op.A.row(i).setZero();
                    op.fixed.push_back(i);
                } else {
                    op.free.push_back(i);
                }
            }
            const auto m = static_cast<Eigen::Index>(op.free.size());
            Eigen::MatrixXd Aff(m, m);
            for (Eigen::Index row = 0; row < m; ++row)
                for (Eigen::Index col = 0; col < m; ++col)
                    Aff(row, col) = op.A(op.free[static_cast<std::size_t>(row)],
                                         op.free[static_cast<std::size_t>(col)]);
            Eigen::ComplexSchur<Eigen::MatrixXcd> schur(Aff.cast<std::complex<double>>());
            op.Q = schur.matrixU();
            op.T = schur.matrixT();
            // Diffusion: no growing eigenvalue, so 1 - gamma c lambda never vanishes.
            const double scale = std::max(1.0, op.T.diagonal().cwiseAbs().maxCoeff());
            if (op.T.diagonal().real().maxCoeff() > 1e-8 * scale)
                throw std::runtime_error("wall-bounded diffusion operator has a growing mode "
                                         "(grid too coarse?)");
        }
    }
    if (!y) implicit_->c = {0.0, 0.0, 0.0};
}

void WallHydrodynamics::set_implicit_coefficients(const double* y) {
    const double* a = field(y, kA);
    const double* b = field(y, kB);
    double cu = 0.0, cb = 0.0;
    for (std::size_t p = 0; p < np_; ++p) {
        const double rho = std::exp(a[p]), s = std::exp(0.5 * b[p]);
        const auto tc = o_.model.transport(units_.n0 * rho, 1.0);
        cu = std::max(cu, 0.5 * tc.eta * s * local_.eta_scale / rho);
        cb = std::max(cb, tc.kappa * s * local_.kappa_scale / rho); // (2/d) kappa~/rho, d = 2
    }
    implicit_->c = {cu, cu, o_.energy_equation ? cb : 0.0};
    if (o_.walls.temperature_jump && o_.walls.any_thermal()) build_implicit(y);
}

void WallHydrodynamics::implicit_rhs(const double* y, double* ydot) const {
    const auto n = static_cast<Eigen::Index>(nx_), m = static_cast<Eigen::Index>(ny_);
    std::fill(ydot, ydot + size(), 0.0);
    for (std::size_t f = 1; f < 4; ++f) {
        const auto& ox = implicit_->op[f - 1][0];
        const auto& oy = implicit_->op[f - 1][1];
        const double c = implicit_->c[f - 1];
        ConstFieldMap X(field(y, f), n, m);
        FieldMap out(ydot + f * np_, n, m);
        out.noalias() = c * (ox.A * X + X * oy.A.transpose());
        for (Eigen::Index i : ox.fixed) out.row(i).setZero(); // fixed rows of A are zero
        for (Eigen::Index j : oy.fixed) out.col(j).setZero();
    }
}

void WallHydrodynamics::explicit_rhs(const double* y, double* ydot) const {
    rhs(y, ydot);
    linear_.resize(size());
    implicit_rhs(y, linear_.data());
    for (std::size_t q = np_; q < 4 * np_; ++q) ydot[q] -= linear_[q];
}

void WallHydrodynamics::solve_implicit(double gamma, const double* r, double* x) const {
    const auto n = static_cast<Eigen::Index>(nx_), m = static_cast<Eigen::Index>(ny_);
    std::copy(r, r + size(), x); // a, the clocks and every fixed value: x = r
    for (std::size_t f = 1; f < 4; ++f) {
        const auto& ox = implicit_->op[f - 1][0];
        const auto& oy = implicit_->op[f - 1][1];
        const double gc = gamma * implicit_->c[f - 1];
        if (gc == 0.0) continue;
        ConstFieldMap R(r + f * np_, n, m);
        FieldMap X(x + f * np_, n, m);
        // Free block: X_FF - gc (A_x X + X A_y^T)_FF = R_FF, with the fixed rows and columns
        // of X known (= R) moved to the right-hand side.
        const auto fx = static_cast<Eigen::Index>(ox.free.size());
        const auto fy = static_cast<Eigen::Index>(oy.free.size());
        Eigen::MatrixXd known = R; // R with the free block zeroed: its fixed values only
        for (Eigen::Index i : ox.free)
            for (Eigen::Index j : oy.free) known(i, j) = 0.0;
        const Eigen::MatrixXd push = ox.A * known + known * oy.A.transpose();
        Eigen::MatrixXd rhs(fx, fy);
        for (Eigen::Index i = 0; i < fx; ++i)
            for (Eigen::Index j = 0; j < fy; ++j) {
                const Eigen::Index I = ox.free[static_cast<std::size_t>(i)];
                const Eigen::Index J = oy.free[static_cast<std::size_t>(j)];
                rhs(i, j) = R(I, J) + gc * push(I, J);
            }
        // Bartels-Stewart: with X = Q_x Y Q_y^T the equation X - gc (A_x X + X A_y^T) = C
        // becomes Y - gc (T_x Y + Y T_y^T) = Q_x^H C conj(Q_y), solved column by column from
        // the last (T_y^T is lower triangular) with one triangular solve each.
        const Eigen::MatrixXcd Ct =
            ox.Q.adjoint() * rhs.cast<std::complex<double>>() * oy.Q.conjugate();
        Eigen::MatrixXcd Y(fx, fy);
        const Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(fx, fx);
        for (Eigen::Index j = fy - 1; j >= 0; --j) {
            Eigen::VectorXcd col = Ct.col(j);
            for (Eigen::Index k = j + 1; k < fy; ++k) col += gc * oy.T(j, k) * Y.col(k);
            const Eigen::MatrixXcd M = I - gc * ox.T - (gc * oy.T(j, j)) * I;
            Y.col(j) = M.triangularView<Eigen::Upper>().solve(col);
        }
        const Eigen::MatrixXd sol = (ox.Q * Y * oy.Q.transpose()).real();
        for (Eigen::Index i = 0; i < fx; ++i)
            for (Eigen::Index j = 0; j < fy; ++j)
                X(ox.free[static_cast<std::size_t>(i)], oy.free[static_cast<std::size_t>(j)]) =
                    sol(i, j);
    }
}

} // namespace granflow::continuum
