// continuum.grid = "auto": the default cell size from the linear theory's shear threshold,
// h <= 2/k_perp* (docs/tradeoff.md, "Cell size per statistic"), and how a scene takes it.

#include "granflow/continuum/config.hpp"
#include "granflow/input_error.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace granflow;
using namespace granflow::continuum;

namespace {

physics::GasModel disks(double alpha) {
    physics::GasModel m;
    m.d = 2;
    m.alpha = alpha;
    return m;
}

ContinuumConfig read(const std::string& continuum_keys, double epsilon = 0.1, double L = 253.0) {
    return read_continuum_config(Scene::from_string(R"([run]
kind = "continuum"
tau_end = 10.0
[system]
dimension = 2
N = 20000
L = )" + std::to_string(L) + R"(
epsilon = )" + std::to_string(epsilon) + R"(
[continuum]
)" + continuum_keys));
}

} // namespace

// The rule's cell against the closed form k_perp^2 = n zeta / (2 eta) of the elastic Enskog
// gas: zeta is proportional to 1 - alpha^2 and eta does not depend on alpha, so 2/k_perp*
// scales as (1 - alpha^2)^(-1/2) (phi = 0.4: 5.4 and 3.9 sigma at alpha = 0.9 and 0.8). Where
// 2/k_perp* passes 8 sigma (phi = 0.245: 8.02 sigma at alpha = 0.9, 15.7 at 0.975) and in an
// elastic gas the cell is the 8 sigma cap.
TEST(AutoGrid, CellFollowsTheShearThresholdUpToTheCap) {
    const double h9 = auto_cell_size(disks(0.9), 0.4);
    const double h8 = auto_cell_size(disks(0.8), 0.4);
    EXPECT_NEAR(h9, 5.35, 0.05);
    EXPECT_NEAR(h9 / h8, std::sqrt((1 - 0.8 * 0.8) / (1 - 0.9 * 0.9)), 1e-9);
    EXPECT_DOUBLE_EQ(auto_cell_size(disks(0.9), 0.245), kAutoCellMax);
    EXPECT_DOUBLE_EQ(auto_cell_size(disks(0.975), 0.245), kAutoCellMax);
    EXPECT_DOUBLE_EQ(auto_cell_size(disks(1.0), 0.245), kAutoCellMax);
    // Below the cap the cell shrinks with density: k_perp* grows with phi.
    EXPECT_LT(auto_cell_size(disks(0.9), 0.6), h9);
}

// The grid: the smallest FFT-friendly multiple of 4 (at least 8) with cells no larger than
// the rule's; a box the rule would give more than 8192 cells a side is refused naming the key.
TEST(AutoGrid, GridIsTheSmallestFastSizeWithCellsNoLargerThanTheRule) {
    for (double L : {20.0, 126.0, 253.0, 500.0, 793.0, 1000.0, 2000.0, 6000.0}) {
        for (double cell : {3.0, 4.4, 8.0, 15.7}) {
            const int m = auto_grid(L, cell);
            EXPECT_EQ(m % 4, 0) << L << " " << cell;
            EXPECT_GE(m, 8);
            EXPECT_LE(L / m, cell * (1 + 1e-12)) << L << " " << cell;
            int rest = m;
            for (int p : {2, 3, 5, 7})
                while (rest % p == 0) rest /= p;
            EXPECT_EQ(rest, 1) << m;
            // No smaller fast multiple of 4 (at least 8) has cells this small.
            for (int k = std::max(8, m - 4); k >= 8 && k < m; k -= 4) {
                int r = k;
                for (int p : {2, 3, 5, 7})
                    while (r % p == 0) r /= p;
                if (r == 1) {
                    EXPECT_GT(L / k, cell) << L << " " << cell << " " << k;
                }
            }
        }
    }
    EXPECT_EQ(auto_grid(253.0, 8.0), 32);
    EXPECT_EQ(auto_grid(1000.0, 8.0), 128);
    EXPECT_EQ(auto_grid(20.0, 8.0), 8);
    EXPECT_THROW(auto_grid(1e5, 4.0), InputError);
    // A particle file on 128 cells: the coarsest divisor at least the rule's grid.
    EXPECT_EQ(grid_dividing(128, 20), 32);
    EXPECT_EQ(grid_dividing(128, 32), 32);
    EXPECT_EQ(grid_dividing(96, 20), 24);
    EXPECT_EQ(grid_dividing(16, 12), 16);
    EXPECT_EQ(grid_dividing(16, 40), 16); // the file's cells already coarser
    EXPECT_EQ(grid_dividing(30, 40), 0);  // no grid the continuum can run on
    EXPECT_EQ(grid_dividing(60, 20), 20);
}

// A scene without continuum.grid, or with "auto", takes the rule; a number is kept as it is;
// another word is refused naming the key.
TEST(AutoGrid, SceneTakesTheRuleUnlessItSetsTheGrid) {
    const auto omitted = read("");
    EXPECT_TRUE(omitted.grid_auto);
    EXPECT_EQ(omitted.hydro.grid, 32); // 253 sigma in cells of at most 8 sigma
    EXPECT_NE(grid_note(omitted).find("32 cells of 7.9"), std::string::npos) << grid_note(omitted);
    // alpha = 0.8: 2/k_perp* = 5.8 sigma, 44 cells, and 44 = 4 x 11 is not a fast size: 48.
    const auto word = read("grid = \"auto\"\n", 0.2);
    EXPECT_TRUE(word.grid_auto);
    EXPECT_EQ(word.hydro.grid, 48);
    const auto set = read("grid = 64\n");
    EXPECT_FALSE(set.grid_auto);
    EXPECT_EQ(set.hydro.grid, 64);
    EXPECT_EQ(grid_note(set), "");
    try {
        read("grid = \"fine\"\n");
        FAIL() << "accepted grid = \"fine\"";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("continuum.grid"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("fine"), std::string::npos) << e.what();
    }
}
