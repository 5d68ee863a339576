// The random fluxes of fluctuating hydrodynamics (Hydrodynamics::random_fluxes): mass, momentum
// and total energy kept on every path. (Their discrete Ito term is checked through the size of
// the energy correction over whole runs: test_cli_continuum.cpp.)

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

using namespace granflow;
using namespace granflow::continuum;

namespace {

HydroOptions fluctuating_options() {
    HydroOptions o;
    o.model = physics::GasModel{2, 1.0, physics::TransportModel::elastic_enskog};
    o.phi0 = 0.25;
    o.L = 60.0; // 16^2 cells of 3.75 sigma: about 4.5 particles per cell, strong noise
    o.grid = 16;
    o.filter_order = 0.0;
    o.fluctuating = true;
    return o;
}

struct Nodal {
    std::vector<double> rho, flow, heat; // per node: rho, rho u~^2, (d/2) rho theta
    std::vector<double> momentum;        // sum rho u~_i
};

Nodal nodal(const Hydrodynamics& h, const double* y) {
    std::vector<spectral::RealField> f(h.field_count());
    for (std::size_t k = 0; k < f.size(); ++k) h.to_real(y, k, f[k]);
    Nodal n;
    const std::size_t np = f[0].size();
    n.momentum.assign(2, 0.0);
    for (std::size_t p = 0; p < np; ++p) {
        const double rho = std::exp(f[0][p]);
        n.rho.push_back(rho);
        n.flow.push_back(rho * (f[1][p] * f[1][p] + f[2][p] * f[2][p]));
        n.heat.push_back(rho * std::exp(f[3][p]));
        n.momentum[0] += rho * f[1][p];
        n.momentum[1] += rho * f[2][p];
    }
    return n;
}

// A smooth state with order-0.3 contrasts in density and temperature and a shear flow.
std::vector<double> smooth_state(const Hydrodynamics& h) {
    std::vector<double> y(h.size(), 0.0);
    const int n = 16;
    std::vector<spectral::RealField> f(4, h.grid().real_field());
    const double k = 2 * std::numbers::pi / n;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const auto p = static_cast<std::size_t>(i * n + j);
            f[0][p] = 0.3 * std::sin(k * i);
            f[1][p] = 0.4 * std::cos(k * j);
            f[2][p] = 0.2 * std::sin(k * (i + j));
            f[3][p] = 0.3 * std::cos(k * (i - j));
        }
    for (std::size_t q = 0; q < 4; ++q) h.from_real(f[q], q, y.data());
    return y;
}

} // namespace

TEST(RandomFluxes, KeepMassMomentumAndTotalEnergyOnEveryPath) {
    const Hydrodynamics h(fluctuating_options());
    const auto y0 = smooth_state(h);
    const auto before = nodal(h, y0.data());
    double total0 = 0.0;
    for (std::size_t p = 0; p < before.rho.size(); ++p) total0 += before.flow[p] + before.heat[p];
    Random rng(7);
    for (int draw = 0; draw < 20; ++draw) {
        auto y = y0;
        h.random_fluxes(y.data(), 0.02, rng);
        const auto after = nodal(h, y.data());
        double total = 0.0, mass = 0.0, mass0 = 0.0, changed = 0.0;
        for (std::size_t p = 0; p < after.rho.size(); ++p) {
            total += after.flow[p] + after.heat[p];
            mass += after.rho[p];
            mass0 += before.rho[p];
            changed = std::max(changed, std::abs(after.heat[p] / before.heat[p] - 1));
        }
        EXPECT_GT(changed, 1e-3) << "the noise moved no heat";
        EXPECT_NEAR(total / total0, 1.0, 1e-13);
        EXPECT_NEAR(mass / mass0, 1.0, 1e-14);
        // sum rho u~ over the 256 nodes, against a typical rho |u~| of 0.4: round-off and the
        // Nyquist modes the state does not hold.
        for (std::size_t i = 0; i < 2; ++i)
            EXPECT_NEAR(after.momentum[i], before.momentum[i], 1e-10) << "component " << i;
    }
}

// The random fluxes reach a cell from its own corners only, with amplitudes that vanish with
// any of the corners' cells' heat: a cell a million times colder than its neighbours takes a
// smaller relative change of its heat than they do (a spectral divergence of noise at the cells
// would bring it its neighbours' heat flux, a change of ln T of order 10^6).
TEST(RandomFluxes, ACellsNoiseVanishesWithItsOwnHeat) {
    const Hydrodynamics h(fluctuating_options());
    std::vector<double> y0(h.size(), 0.0);
    const std::size_t n = 16, cold = 5 * n + 9;
    {
        std::vector<spectral::RealField> f(4, h.grid().real_field());
        f[3][cold] = std::log(1e-6);
        for (std::size_t q = 0; q < 4; ++q) h.from_real(f[q], q, y0.data());
    }
    spectral::RealField b0, b;
    h.to_real(y0.data(), 3, b0);
    ASSERT_LT(b0[cold], -12.0); // still a cold cell without the Nyquist modes
    Random rng(11);
    double cold_change = 0.0, hot_change2 = 0.0, hot_count = 0.0;
    for (int draw = 0; draw < 20; ++draw) {
        auto y = y0;
        h.random_fluxes(y.data(), 0.02, rng);
        h.to_real(y.data(), 3, b);
        cold_change = std::max(cold_change, std::abs(b[cold] - b0[cold]));
        for (std::size_t p = 0; p < n * n; ++p)
            if (p != cold) {
                hot_change2 += (b[p] - b0[p]) * (b[p] - b0[p]);
                hot_count += 1.0;
            }
    }
    const double hot_rms = std::sqrt(hot_change2 / hot_count);
    EXPECT_GT(hot_rms, 1e-3) << "the noise moved no heat";
    EXPECT_LT(cold_change, hot_rms) << "largest change of ln T in the cold cell";
}

// continuum.noise = "granular": the random stress's variance times the particles' measured
// ratio r(alpha, phi). From a uniform state the same draws then give velocity kicks sqrt(r) times
// the Landau-Lifshitz ones, so the flow energy they make is r times as large (in a short
// substep: over a long one the kicks' own heat moves the amplitudes).
TEST(RandomFluxes, GranularNoiseScalesTheStressVarianceByTheMeasuredRatio) {
    auto o = fluctuating_options();
    o.model = physics::GasModel{2, 0.9, physics::TransportModel::elastic_enskog};
    o.phi0 = 0.05;
    const double r = physics::measured_stress_noise_ratio(0.9, 0.05);
    ASSERT_GT(std::abs(r - 1.0), 0.02); // a ratio the test can see
    const Hydrodynamics ll(o);
    o.granular_noise = true;
    const Hydrodynamics granular(o);
    const std::vector<double> uniform(ll.size(), 0.0);
    auto flow = [&](const Hydrodynamics& h) {
        Random rng(3);
        auto y = uniform;
        h.random_fluxes(y.data(), 1e-5, rng);
        const auto n = nodal(h, y.data());
        double sum = 0.0;
        for (double f : n.flow) sum += f;
        return sum;
    };
    const double e_ll = flow(ll), e_granular = flow(granular);
    EXPECT_GT(e_ll, 0.0);
    EXPECT_NEAR(e_granular / e_ll, r, 1e-5 * r);
}
