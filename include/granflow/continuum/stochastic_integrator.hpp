#pragma once
// Fixed-step integration of fluctuating hydrodynamics by splitting (Strang): half a step of
// the random stress and heat flux (Hydrodynamics::random_fluxes, which moves energy between
// flow and heat exactly on every path), a whole step of the deterministic equations by the
// strong-stability-preserving RK3 of Shu and Osher,
//   U1 = U + dt L(U); U2 = 3/4 U + 1/4 [U1 + dt L(U1)]; U' = 1/3 U + 2/3 [U2 + dt L(U2)],
// then the other half step of the random fluxes, with independent numbers.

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
    const Hydrodynamics& h_;
    double dt_;
    Random rng_;
    std::vector<double> u1_, u2_, f_;
    long steps_ = 0;
};

} // namespace granflow::continuum
