// The distributed continuum against the one-rank one, run under mpirun with 2 ranks
// (tests/CMakeLists.txt): every rank builds both, the one-rank solver on the whole grid and
// the distributed one on its slab, and compares its slab of the results.
#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/parallel/communicator.hpp"
#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granflow;
using namespace granflow::continuum;

namespace {

const parallel::Communicator& world() {
    return parallel::Communicator::world();
}

HydroOptions options(int d, int grid) {
    HydroOptions o;
    o.model = physics::GasModel{d, 0.9, physics::TransportModel::elastic_enskog};
    o.phi0 = d == 2 ? 0.25 : 0.2;
    o.L = d == 2 ? 200.0 : 60.0;
    o.grid = grid;
    o.shock_viscosity = 10.0;
    o.packing_pressure = 30.0;
    return o;
}

// A smooth random state with order-one contrasts (so that every term of the equations and the
// packed-phase pressure's onset are exercised), with a grid-scale roughness of a hundredth of
// its amplitude for the spectral filter (and its booked energy) to act on: the same on every
// rank.
std::vector<double> random_state(const Hydrodynamics& serial) {
    std::vector<double> y(serial.size(), 0.0);
    Random rng(11);
    const auto& g = serial.grid();
    for (std::size_t f = 0; f < serial.field_count(); ++f) {
        auto* c = serial.field(y.data(), f);
        for (std::size_t s = 0; s < g.spectral_size(); ++s) {
            const double k2 = g.k_squared(s) * g.spacing() * g.spacing();
            if (g.nyquist(s)) continue;
            const double amp =
                0.02 * static_cast<double>(g.real_size()) * (k2 > 1.0 ? 0.01 : std::exp(-4.0 * k2));
            c[s] = {amp * rng.normal(), amp * rng.normal()};
        }
        // Real fields: the x = 0 plane must be Hermitian; make it so through a round trip.
        spectral::RealField r;
        serial.to_real(y.data(), f, r);
        serial.from_real(r, f, y.data());
    }
    y[serial.clock_index()] = 3.0;
    y[serial.clock_index() + 1] = 0.25;
    return y;
}

double max_abs(const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

void expect_same_rhs(int d, int grid) {
    const HydroOptions o = options(d, grid);
    const Hydrodynamics serial(o);
    const Hydrodynamics dist(o, world());
    ASSERT_TRUE(world().distributed()) << "run under mpirun -np 2";
    const auto global = random_state(serial);
    std::vector<double> local(dist.size());
    dist.scatter_state(global.data(), local.data());
    // The scatter and gather are inverse.
    const auto back = dist.gather_state(local.data());
    if (world().root()) {
        ASSERT_EQ(back.size(), global.size());
        for (std::size_t i = 0; i < global.size(); ++i) ASSERT_EQ(back[i], global[i]) << i;
    }
    std::vector<double> f_serial(serial.size()), f_dist(dist.size());
    serial.rhs(global.data(), f_serial.data());
    dist.rhs(local.data(), f_dist.data());
    const auto gathered = dist.gather_state(f_dist.data());
    if (world().root()) {
        const double scale = max_abs(f_serial);
        ASSERT_GT(scale, 0.0);
        double worst = 0;
        for (std::size_t i = 0; i < f_serial.size(); ++i)
            worst = std::max(worst, std::abs(gathered[i] - f_serial[i]));
        EXPECT_LT(worst, 1e-12 * scale) << "d = " << d << ": " << worst << " of " << scale;
        // The clock, the dissipation, the packed-phase store and the filter's energy rates
        // (reductions over both slabs); the roughness gives the filter's a rate to compare.
        ASSERT_TRUE(serial.books_filter());
        EXPECT_GT(std::abs(f_serial[serial.filter_index()]),
                  1e-6 * std::abs(f_serial[serial.clock_index() + 1]));
        for (std::size_t i = serial.clock_index(); i < serial.size(); ++i)
            EXPECT_NEAR(gathered[i], f_serial[i], 1e-12 * std::abs(f_serial[i])) << i;
    }
    // Reductions: mass, momentum, step limits, the packing potential.
    EXPECT_NEAR(dist.mass(local.data()), serial.mass(global.data()), 1e-13);
    const auto pd = dist.scaled_momentum(local.data()), ps = serial.scaled_momentum(global.data());
    for (int i = 0; i < d; ++i) EXPECT_NEAR(pd[i], ps[i], 1e-13);
    const auto ld = dist.step_limits(local.data(), false),
               ls = serial.step_limits(global.data(), false);
    EXPECT_NEAR(ld.advective / ls.advective, 1.0, 1e-12);
    EXPECT_NEAR(ld.diffusive / ls.diffusive, 1.0, 1e-12);
    // The projection onto the invariants moves the same modes by the same amounts.
    auto yd = local;
    auto ys = global;
    const std::vector<double> target(static_cast<std::size_t>(d), 0.01);
    dist.project(yd.data(), 1.02, target);
    serial.project(ys.data(), 1.02, target);
    const auto projected = dist.gather_state(yd.data());
    if (world().root()) {
        for (std::size_t i = 0; i < ys.size(); ++i)
            ASSERT_NEAR(projected[i], ys[i], 1e-10 * (1 + std::abs(ys[i]))) << i;
    }
}

} // namespace

TEST(Distributed, RightHandSideOnTwoRanksIsTheOneRankOne2D) {
    expect_same_rhs(2, 48);
}

TEST(Distributed, RightHandSideOnTwoRanksIsTheOneRankOne3D) {
    expect_same_rhs(3, 16);
}

int main(int argc, char** argv) {
    parallel::Session session(argc, argv);
    ::testing::InitGoogleTest(&argc, argv);
    // Only rank 0 reports (the others' failures show in the exit code).
    if (!world().root()) {
        auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
        delete listeners.Release(listeners.default_result_printer());
    }
    const int failed = RUN_ALL_TESTS();
    return world().max(failed);
}
