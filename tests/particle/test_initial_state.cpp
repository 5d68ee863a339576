#include "initial_state.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

using namespace granflow;
using namespace granflow::particle;

namespace {
template <int D>
double min_distance(const std::vector<Vec<D>>& r, double L) {
    // O(N^2) on purpose: independent of the generator's cell grid.
    double best = 1e300;
    for (std::size_t i = 0; i < r.size(); ++i)
        for (std::size_t j = i + 1; j < r.size(); ++j) {
            double d2 = 0;
            for (int k = 0; k < D; ++k) {
                double d = r[i][k] - r[j][k];
                d -= L * std::nearbyint(d / L);
                d2 += d * d;
            }
            best = std::min(best, d2);
        }
    return std::sqrt(best);
}
} // namespace

TEST(InitialState, NoOverlapsFromDiluteToDense2D) {
    for (double phi : {0.05, 0.3, 0.45, 0.6, 0.7}) {
        const std::size_t N = 1500;
        const double L = std::sqrt(N / physics::number_density(2, phi));
        Random rng(1);
        const auto r = random_positions<2>(N, L, rng);
        ASSERT_EQ(r.size(), N);
        EXPECT_GE(min_distance<2>(r, L), 1.0) << "phi = " << phi;
        for (const auto& x : r)
            for (double c : x) EXPECT_TRUE(c >= 0 && c < L);
    }
}

TEST(InitialState, NoOverlapsFromDiluteToDense3D) {
    for (double phi : {0.1, 0.3, 0.5}) {
        const std::size_t N = 1500;
        const double L = std::cbrt(N / physics::number_density(3, phi));
        Random rng(2);
        EXPECT_GE(min_distance<3>(random_positions<3>(N, L, rng), L), 1.0) << "phi = " << phi;
    }
}

TEST(InitialState, HundredThousandDisksAtPhi07InSeconds) {
    const std::size_t N = 100000;
    const double L = std::sqrt(N / physics::number_density(2, 0.7));
    Random rng(3);
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = random_positions<2>(N, L, rng);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.size(), N);
    std::printf("100000 disks at phi = 0.7 in %.3f s\n", s);
    Random rng2(4);
    const double L2 = std::sqrt(N / physics::number_density(2, 0.35));
    EXPECT_EQ(random_positions<2>(N, L2, rng2).size(), N); // random sequential addition
}

TEST(InitialState, UnreachableDensityIsRefusedWithPhiInTheMessage) {
    const std::size_t N = 1000;
    const double L = std::sqrt(N / physics::number_density(2, 0.92)); // above close packing
    Random rng(5);
    try {
        random_positions<2>(N, L, rng);
        FAIL() << "no error";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("phi = 0.92"), std::string::npos) << e.what();
    }
}

TEST(InitialState, MaxwellianHasZeroMomentumAndUnitTemperature) {
    Random rng(6);
    const auto v = maxwellian_velocities<3>(5000, 1.0, rng);
    double g[3] = {0, 0, 0}, e = 0;
    for (const auto& x : v)
        for (int k = 0; k < 3; ++k) {
            g[k] += x[k];
            e += 0.5 * x[k] * x[k];
        }
    for (double c : g) EXPECT_NEAR(c, 0.0, 1e-10);
    EXPECT_NEAR(2 * e / (3 * 5000.0), 1.0, 1e-13);
}

TEST(InitialState, SameSeedSameState) {
    Random a(9), b(9);
    EXPECT_EQ(random_positions<2>(300, 40.0, a), random_positions<2>(300, 40.0, b));
}
