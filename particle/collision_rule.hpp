#pragma once
// Smooth inelastic hard-sphere collision (docs/physics.md section 1) and the TC model of
// Luding & McNamara (docs/physics.md section 9). Pure functions: no event or cell logic here.

#include "vec.hpp"

#include <cmath>

namespace granflow::particle {

struct CollisionResult {
    double normal_velocity; // g . sigma_hat before the collision (negative when approaching)
    double energy_loss;     // (1/4) m (1 - alpha^2) (g . sigma_hat)^2
    double virial;          // r_ij . Delta p_i, for the collisional pressure
};

// sep = r_i - r_j at contact (|sep| ~ sigma = 1); updates v_i, v_j in place:
// v_i' = v_i - (1+alpha)/2 (g.n) n,  v_j' = v_j + (1+alpha)/2 (g.n) n.
template <int D>
inline CollisionResult apply_collision(const Vec<D>& sep, Vec<D>& vi, Vec<D>& vj, double alpha) {
    const double r2 = dot<D>(sep, sep);
    const double inv_r = 1.0 / std::sqrt(r2);
    Vec<D> n{};
    for (int k = 0; k < D; ++k) n[k] = sep[k] * inv_r;
    double gn = 0.0;
    for (int k = 0; k < D; ++k) gn += (vi[k] - vj[k]) * n[k];
    const double impulse = 0.5 * (1.0 + alpha) * gn;
    for (int k = 0; k < D; ++k) {
        vi[k] -= impulse * n[k];
        vj[k] += impulse * n[k];
    }
    return {gn, 0.25 * (1.0 - alpha * alpha) * gn * gn, -impulse * r2 * inv_r};
}

// TC model: a collision is elastic if either partner collided less than t_c ago.
inline bool tc_model_makes_elastic(double now, double last_i, double last_j, double tc) {
    return tc > 0.0 && (now - last_i < tc || now - last_j < tc);
}

} // namespace granflow::particle
