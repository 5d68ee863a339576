#include "granflow/continuum/stochastic_integrator.hpp"

#include <cmath>
#include <stdexcept>

namespace granflow::continuum {

StochasticRk3::StochasticRk3(const Hydrodynamics& hydro, double dt, std::uint64_t seed)
    : h_(hydro), dt_(dt), rng_(seed) {
    if (!(dt > 0)) throw std::invalid_argument("fluctuating hydrodynamics needs a fixed step");
    u1_.resize(h_.size());
    u2_.resize(h_.size());
    f_.resize(h_.size());
}

void StochasticRk3::step(double* y, const std::function<void(double*)>& after) {
    const std::size_t n = h_.size();
    h_.random_fluxes(y, 0.5 * dt_, rng_);
    // SSP-RK3 weighs its three stages' tendencies 1/6, 1/6, 2/3 in the step.
    h_.rhs(y, f_.data());
    h_.book_nyquist(dt_ / 6.0);
    for (std::size_t i = 0; i < n; ++i) u1_[i] = y[i] + dt_ * f_[i];
    h_.rhs(u1_.data(), f_.data());
    h_.book_nyquist(dt_ / 6.0);
    for (std::size_t i = 0; i < n; ++i) u2_[i] = 0.75 * y[i] + 0.25 * (u1_[i] + dt_ * f_[i]);
    h_.rhs(u2_.data(), f_.data());
    h_.book_nyquist(2.0 * dt_ / 3.0);
    for (std::size_t i = 0; i < n; ++i) y[i] = y[i] / 3.0 + 2.0 / 3.0 * (u2_[i] + dt_ * f_[i]);
    h_.random_fluxes(y, 0.5 * dt_, rng_);
    for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(y[i]))
            throw std::runtime_error("non-finite state after a stochastic step");
    if (after) after(y);
    ++steps_;
}

} // namespace granflow::continuum
