// The NONLINEAR continuum solver, started from small single-mode perturbations of the HCS,
// grows or decays at the eigenvalues of the linear theory M(k) (computed independently in
// linear_theory.cpp from the same gas model) within 1%: shear, heat and sound modes at two
// wavenumbers each. Also: the homogeneous state is a fixed point (Haff's law exactly).

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/time_integrator.hpp"
#include "granflow/linear_theory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

using namespace granflow;
using namespace granflow::continuum;
using Complex = std::complex<double>;

namespace {

HydroOptions options(physics::TransportModel model = physics::TransportModel::elastic_enskog) {
    HydroOptions o;
    o.model = physics::GasModel{2, 0.9, model};
    o.phi0 = 0.25;
    o.L = 100.0;
    o.grid = 32;
    return o;
}

// Real field f(x) = Re[A e^{i k x}] on the grid (x in units of l0).
spectral::RealField wave(const Hydrodynamics& h, int m, Complex A) {
    const auto& g = h.grid();
    const int n = g.points_per_side();
    spectral::RealField r = g.real_field();
    const double k = 2 * std::numbers::pi * m / g.side();
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            r[static_cast<std::size_t>(y) * n + x] =
                std::real(A * std::exp(Complex(0, k * x * g.spacing())));
    return r;
}

struct Evolution {
    std::vector<Complex> start, end;
};

// Integrates from `state` for tau_H = T; returns the mode-m coefficients of every field.
Evolution evolve(const Hydrodynamics& h, std::vector<double> state, int m, double T,
                 const std::string& method = "erk5") {
    IntegratorConfig c;
    c.method = parse_method(method);
    c.rtol = 1e-11;
    c.atol = 1e-16;
    const bool imex = is_imex(c.method);
    c.newton_krylov = h.options().variable_implicit;
    TimeIntegrator integ(
        h.size(), c,
        [&](double, const double* y, double* f) { imex ? h.explicit_rhs(y, f) : h.rhs(y, f); },
        imex
            ? TimeIntegrator::Rhs([&](double, const double* y, double* f) { h.implicit_rhs(y, f); })
            : TimeIntegrator::Rhs{},
        imex ? TimeIntegrator::LinearSolve(
                   [&](double g, const double* b, double* x) { h.solve_implicit(g, b, x); })
             : TimeIntegrator::LinearSolve{},
        parallel::Communicator::single(),
        c.newton_krylov
            ? std::function<void(const double*)>([&](const double* y) { h.precondition_at(y); })
            : std::function<void(const double*)>{});
    Evolution e;
    for (std::size_t f = 0; f < h.field_count(); ++f)
        e.start.push_back(h.field(state.data(), f)[m]);
    integ.reset(0.0, state.data());
    integ.advance_to(T, state.data());
    for (std::size_t f = 0; f < h.field_count(); ++f) e.end.push_back(h.field(state.data(), f)[m]);
    return e;
}

// Starts the longitudinal mode of wavenumber index m at amplitude 1e-6 and measures its
// complex rate over tau_H = 8 from its largest component (every component evolves as
// exp(z tau)).
Complex measured_rate(const Hydrodynamics& h, int m, const LinearTheory::Mode& mode,
                      const std::string& method = "erk5") {
    std::vector<double> y(h.size(), 0.0);
    const Complex A = 1e-6;
    h.from_real(wave(h, m, A * mode.vector[0]), 0, y.data()); // a ~ delta rho
    h.from_real(wave(h, m, A * mode.vector[1]), 1, y.data()); // u_x = w_par
    h.from_real(wave(h, m, A * mode.vector[2]), 3, y.data()); // b ~ theta
    const double T = 8.0;
    const auto e = evolve(h, y, m, T, method);
    std::size_t f = 0;
    for (std::size_t i : {0u, 1u, 3u})
        if (std::abs(e.start[i]) > std::abs(e.start[f])) f = i;
    const Complex ratio = e.end[f] / e.start[f];
    return {std::log(std::abs(ratio)) / T, std::arg(ratio) / T};
}

} // namespace

TEST(ContinuumValidation, HomogeneousCoolingStateIsAFixedPoint) {
    const Hydrodynamics h(options());
    std::vector<double> y(h.size(), 0.0), f(h.size());
    h.rhs(y.data(), f.data());
    double worst = 0;
    for (std::size_t i = 0; i < h.clock_index(); ++i) worst = std::max(worst, std::abs(f[i]));
    EXPECT_LT(worst, 1e-12);
    EXPECT_NEAR(f[h.clock_index()], 1.0, 1e-14); // the collision clock runs at the HCS rate
    // Haff's dissipation: W = (d/2)(e^{zeta* tau} - 1) in units of T_H, so W' = (d/2) zeta*.
    EXPECT_NEAR(f[h.clock_index() + 1], h.zeta_star(), 1e-14);
    // A uniform state has nothing for the filter to take.
    ASSERT_TRUE(h.books_filter());
    EXPECT_EQ(f[h.filter_index()], 0.0);
    EXPECT_NEAR(h.zeta_star(), 2 * physics::gamma0(2, 0.9), 1e-15);
    // Garzo-Dufty's Sonine-corrected cooling rate: zeta* = 2 gamma0 (1 + 3 a2/16).
    const Hydrodynamics gd(options(physics::TransportModel::garzo_dufty));
    EXPECT_NEAR(gd.zeta_star(),
                2 * physics::gamma0(2, 0.9) * (1 + 3 * physics::sonine_a2(2, 0.9) / 16), 1e-15);
}

TEST(ContinuumValidation, ShearModesGrowAtTheLinearRates) {
    const Hydrodynamics h(options());
    const LinearTheory lt(options().model, 0.25);
    for (int m : {1, 3}) {
        std::vector<double> y(h.size(), 0.0);
        h.from_real(wave(h, m, Complex(1e-6, 0)), 2, y.data()); // u_y(x): transverse to k
        const double T = 10.0;
        const auto e = evolve(h, y, m, T);
        const double measured = std::log(std::abs(e.end[2] / e.start[2])) / T;
        const double k = 2 * std::numbers::pi * m / 100.0;
        const double theory = lt.shear_rate(k);
        std::printf("shear m=%d q=%.3f: measured %.6f theory %.6f\n", m, k / std::sqrt(lt.gamma0()),
                    measured, theory);
        EXPECT_NEAR(measured / theory, 1.0, 0.01);
    }
}

// With Garzo-Dufty the heat flux has its mu grad n part, so the heat and sound modes test it too.
TEST(ContinuumValidation, HeatAndSoundModesFollowTheEigenvaluesOfM) {
    for (auto model :
         {physics::TransportModel::elastic_enskog, physics::TransportModel::garzo_dufty}) {
        const Hydrodynamics h(options(model));
        const LinearTheory lt(options(model).model, 0.25);
        std::printf("%s\n", physics::to_string(model).c_str());
        for (int m : {1, 2}) {
            const double k = 2 * std::numbers::pi * m / 100.0;
            for (const auto& mode : lt.longitudinal_modes(k)) {
                const Complex measured = measured_rate(h, m, mode);
                std::printf("m=%d q=%.3f mode z = %+.6f%+.6fi: measured %+.6f%+.6fi\n", m,
                            k / std::sqrt(lt.gamma0()), mode.rate.real(), mode.rate.imag(),
                            measured.real(), measured.imag());
                EXPECT_LT(std::abs(measured - mode.rate), 0.01 * std::abs(mode.rate));
            }
        }
    }
}

// The cluster closure (shock viscosity, packed-phase pressure: on by default in scenes) is
// quadratic in the velocity gradient and zero below random close packing, so small modes grow
// at the same rates with it as without: sound and heat modes to 1e-6 of their rates.
TEST(ContinuumValidation, ClusterClosureLeavesTheLinearModesUnchanged) {
    auto closed_options = options();
    closed_options.shock_viscosity = 10.0;
    closed_options.packing_pressure = 10.0;
    closed_options.knudsen_limit = 1.0; // l0 = 0.79 sigma, cells of 3.1 sigma: inactive
    const Hydrodynamics plain(options()), closed(closed_options);
    const LinearTheory lt(options().model, 0.25);
    for (int m : {1, 2}) {
        const double k = 2 * std::numbers::pi * m / 100.0;
        for (const auto& mode : lt.longitudinal_modes(k)) {
            const Complex rate[2] = {measured_rate(plain, m, mode), measured_rate(closed, m, mode)};
            std::printf("m=%d mode z = %+.8f%+.8fi: without %+.8f%+.8fi, with %+.8f%+.8fi\n", m,
                        mode.rate.real(), mode.rate.imag(), rate[0].real(), rate[0].imag(),
                        rate[1].real(), rate[1].imag());
            EXPECT_LT(std::abs(rate[1] - rate[0]), 1e-6 * std::abs(mode.rate));
            EXPECT_LT(std::abs(rate[1] - mode.rate), 0.01 * std::abs(mode.rate));
        }
    }
}

TEST(ContinuumValidation, ImexIntegrationAgreesWithExplicit) {
    const Hydrodynamics h(options());
    std::vector<double> y(h.size(), 0.0);
    h.from_real(wave(h, 2, Complex(1e-3, 0)), 2, y.data());
    h.from_real(wave(h, 1, Complex(0, 1e-3)), 0, y.data());
    const auto a = evolve(h, y, 2, 5.0, "erk5"), b = evolve(h, y, 2, 5.0, "imex4");
    EXPECT_LT(std::abs(a.end[2] - b.end[2]), 1e-6 * std::abs(a.end[2]));
}

// continuum.implicit = "variable": the whole viscous stress and heat flux implicit (Newton-
// Krylov). The two parts add up to the whole tendency, the implicit one vanishes in the HCS,
// and the modes grow at the explicit solver's rates.
TEST(ContinuumValidation, VariableCoefficientImplicitSplitKeepsTheTendencyAndTheModes) {
    auto o = options();
    o.shock_viscosity = 10.0;
    o.packing_pressure = 10.0;
    o.variable_implicit = true;
    const Hydrodynamics h(o);
    // A state with order-one contrasts and flows (a dense spot above the packing onset).
    std::vector<double> y(h.size(), 0.0), whole(h.size()), ex(h.size()), im(h.size());
    h.from_real(wave(h, 1, Complex(1.2, 0.3)), 0, y.data());
    h.from_real(wave(h, 2, Complex(0.0, 0.8)), 1, y.data());
    h.from_real(wave(h, 1, Complex(0.5, 0.0)), 2, y.data());
    h.from_real(wave(h, 3, Complex(0.4, -0.2)), 3, y.data());
    h.rhs(y.data(), whole.data());
    h.explicit_rhs(y.data(), ex.data());
    h.implicit_rhs(y.data(), im.data());
    double scale = 0, worst = 0, diffusive = 0;
    for (std::size_t i = 0; i < y.size(); ++i) {
        scale = std::max(scale, std::abs(whole[i]));
        worst = std::max(worst, std::abs(ex[i] + im[i] - whole[i]));
        diffusive = std::max(diffusive, std::abs(im[i]));
    }
    EXPECT_LT(worst, 1e-12 * scale);
    EXPECT_GT(diffusive, 1e-3 * scale); // the implicit part is not empty
    // The clock and the booked energies are the explicit part's, except what the filter
    // takes of the implicit part's diffusion (booked with it).
    for (std::size_t i = h.clock_index(); i < y.size(); ++i) {
        if (i != h.filter_index()) {
            EXPECT_EQ(im[i], 0.0);
        }
    }
    std::vector<double> hcs(h.size(), 0.0);
    h.implicit_rhs(hcs.data(), im.data());
    for (double v : im) EXPECT_LT(std::abs(v), 1e-14);
    // Modes: the rates of the explicit solver (erk5) to 1e-6.
    const Hydrodynamics plain(options());
    const LinearTheory lt(options().model, 0.25);
    for (int m : {1, 2}) {
        const double k = 2 * std::numbers::pi * m / 100.0;
        for (const auto& mode : lt.longitudinal_modes(k)) {
            const Complex a = measured_rate(plain, m, mode), b = measured_rate(h, m, mode, "imex4");
            std::printf("m=%d mode z = %+.8f%+.8fi: erk5 %+.8f%+.8fi, imex4 variable %+.8f%+.8fi\n",
                        m, mode.rate.real(), mode.rate.imag(), a.real(), a.imag(), b.real(),
                        b.imag());
            EXPECT_LT(std::abs(b - a), 1e-6 * std::abs(mode.rate));
        }
    }
}

TEST(ContinuumValidation, ThreeDimensionalShearAndHeatModesFromTheSameCode) {
    HydroOptions o;
    o.model = physics::GasModel{3, 0.9, physics::TransportModel::elastic_enskog};
    o.phi0 = 0.2;
    o.L = 60.0;
    o.grid = 16;
    const Hydrodynamics h(o);
    const LinearTheory lt(o.model, 0.2);
    const auto& g = h.grid();
    const int n = g.points_per_side();
    const double k = 2 * std::numbers::pi / o.L;
    // Shear: u_z(x) = A cos(k x).
    std::vector<double> y(h.size(), 0.0);
    spectral::RealField r = g.real_field();
    for (int z = 0; z < n; ++z)
        for (int yy = 0; yy < n; ++yy)
            for (int x = 0; x < n; ++x)
                r[(static_cast<std::size_t>(z) * n + yy) * n + x] =
                    1e-6 * std::cos(2 * std::numbers::pi * x / n);
    h.from_real(r, 3, y.data());
    const auto e = evolve(h, y, 1, 6.0);
    const double measured = std::log(std::abs(e.end[3] / e.start[3])) / 6.0;
    std::printf("3D shear: measured %.6f theory %.6f\n", measured, lt.shear_rate(k));
    EXPECT_NEAR(measured / lt.shear_rate(k), 1.0, 0.01);
    // Heat mode (the eigenvalue with the largest real part at this k), from its eigenvector.
    auto modes = lt.longitudinal_modes(k);
    const auto heat =
        *std::max_element(modes.begin(), modes.end(), [](const auto& a, const auto& b) {
            return a.rate.real() < b.rate.real();
        });
    std::vector<double> y2(h.size(), 0.0);
    for (int f : {0, 1, 4}) {
        const Complex c = 1e-6 * heat.vector[f == 0 ? 0 : (f == 1 ? 1 : 2)];
        for (int z = 0; z < n; ++z)
            for (int yy = 0; yy < n; ++yy)
                for (int x = 0; x < n; ++x)
                    r[(static_cast<std::size_t>(z) * n + yy) * n + x] =
                        std::real(c * std::exp(Complex(0, 2 * std::numbers::pi * x / n)));
        h.from_real(r, static_cast<std::size_t>(f), y2.data());
    }
    const auto e2 = evolve(h, y2, 1, 6.0);
    const double m2 = std::log(std::abs(e2.end[0] / e2.start[0])) / 6.0;
    std::printf("3D heat: measured %.6f theory %.6f\n", m2, heat.rate.real());
    EXPECT_NEAR(m2 / heat.rate.real(), 1.0, 0.01);
}
