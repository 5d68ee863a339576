#include "collision_rule.hpp"

#include <gtest/gtest.h>

using namespace granflow::particle;

TEST(CollisionRule, ConservesMomentumAndLosesTheStatedEnergy) {
    const Vec<2> sep{0.6, 0.8}; // unit vector from j to i
    for (double alpha : {1.0, 0.9, 0.5}) {
        Vec<2> vi{-1.0, 0.3}, vj{0.5, -0.2};
        const Vec<2> vi0 = vi, vj0 = vj;
        const auto res = apply_collision<2>(sep, vi, vj, alpha);
        const double gn = (vi0[0] - vj0[0]) * 0.6 + (vi0[1] - vj0[1]) * 0.8;
        EXPECT_NEAR(res.normal_velocity, gn, 1e-15);
        for (int k = 0; k < 2; ++k) EXPECT_NEAR(vi[k] + vj[k], vi0[k] + vj0[k], 1e-15);
        const double e0 = 0.5 * (dot<2>(vi0, vi0) + dot<2>(vj0, vj0));
        const double e1 = 0.5 * (dot<2>(vi, vi) + dot<2>(vj, vj));
        EXPECT_NEAR(e0 - e1, 0.25 * (1 - alpha * alpha) * gn * gn, 1e-14);
        // Normal relative velocity reversed and scaled by alpha; tangential part unchanged.
        const double gn1 = (vi[0] - vj[0]) * 0.6 + (vi[1] - vj[1]) * 0.8;
        EXPECT_NEAR(gn1, -alpha * gn, 1e-14);
        const double gt0 = -(vi0[0] - vj0[0]) * 0.8 + (vi0[1] - vj0[1]) * 0.6;
        const double gt1 = -(vi[0] - vj[0]) * 0.8 + (vi[1] - vj[1]) * 0.6;
        EXPECT_NEAR(gt1, gt0, 1e-14);
    }
}

TEST(CollisionRule, TcModelMakesRecentCollidersElastic) {
    EXPECT_FALSE(tc_model_makes_elastic(10.0, 1.0, 2.0, 0.0)); // off
    EXPECT_TRUE(tc_model_makes_elastic(10.0, 9.95, 2.0, 0.1));
    EXPECT_TRUE(tc_model_makes_elastic(10.0, 2.0, 9.95, 0.1));
    EXPECT_FALSE(tc_model_makes_elastic(10.0, 9.8, 9.85, 0.1));
}
