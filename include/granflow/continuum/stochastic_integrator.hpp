#pragma once
// Fixed-step integration of fluctuating hydrodynamics: the three-stage Runge-Kutta scheme of
// Delong, Griffith, Vanden-Eijnden and Donev (PRE 87, 033302, 2013), weak order two for
// additive noise. Stage k sees the noise W_k = W_a + beta_k W_b with two independent normal
// fields per step, beta = ((2 sqrt2 + sqrt3)/5, (-4 sqrt2 + 3 sqrt3)/5, (sqrt2 - 2 sqrt3)/10):
//   U1 = U + dt L(U, W1); U2 = 3/4 U + 1/4 [U1 + dt L(U1, W2)];
//   U' = 1/3 U + 2/3 [U2 + dt L(U2, W3)].

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/random.hpp"

#include <functional>
#include <vector>

namespace granflow::continuum {

class StochasticRk3 {
  public:
    StochasticRk3(const Hydrodynamics& hydro, double dt, std::uint64_t seed);
    // One step of dt; `after` (the projection onto the invariants) runs on the new state.
    void step(double* y, const std::function<void(double*)>& after);
    long steps() const { return steps_; }
    long rhs_evaluations() const { return 3 * steps_; }
    double dt() const { return dt_; }

  private:
    void stage_noise(double beta);
    const Hydrodynamics& h_;
    double dt_, scale_;
    Random rng_;
    std::vector<spectral::RealField> wa_, wb_, w_;
    std::vector<double> u1_, u2_, f_;
    long steps_ = 0;
};

} // namespace granflow::continuum
