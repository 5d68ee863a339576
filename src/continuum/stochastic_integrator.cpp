#include "granflow/continuum/stochastic_integrator.hpp"

#include <cmath>
#include <stdexcept>

namespace granflow::continuum {

StochasticRk3::StochasticRk3(const Hydrodynamics& hydro, double dt, std::uint64_t seed)
    : h_(hydro), dt_(dt), rng_(seed) {
    if (!(dt > 0)) throw std::invalid_argument("fluctuating hydrodynamics needs a fixed step");
    // Discrete white noise: each padded cell's normal divided by sqrt(cell volume x dt).
    scale_ = 1.0 / std::sqrt(h_.padded_cell_volume() * dt_);
    const std::size_t nq = h_.noise_count(), np = h_.padded_size();
    wa_.assign(nq, spectral::RealField(np));
    wb_.assign(nq, spectral::RealField(np));
    w_.assign(nq, spectral::RealField(np));
    u1_.resize(h_.size());
    u2_.resize(h_.size());
    f_.resize(h_.size());
}

void StochasticRk3::stage_noise(double beta) {
    for (std::size_t q = 0; q < w_.size(); ++q)
        for (std::size_t p = 0; p < w_[q].size(); ++p)
            w_[q][p] = scale_ * (wa_[q][p] + beta * wb_[q][p]);
}

void StochasticRk3::step(double* y, const std::function<void(double*)>& after) {
    const double r2 = std::sqrt(2.0), r3 = std::sqrt(3.0);
    const double beta[3] = {(2 * r2 + r3) / 5, (-4 * r2 + 3 * r3) / 5, (r2 - 2 * r3) / 10};
    for (auto* w : {&wa_, &wb_})
        for (auto& field : *w)
            for (double& x : field) x = rng_.normal();
    const std::size_t n = h_.size();
    h_.set_noise(&w_);
    struct Off {
        const Hydrodynamics& h;
        ~Off() { h.set_noise(nullptr); }
    } off{h_};
    stage_noise(beta[0]);
    h_.rhs(y, f_.data());
    for (std::size_t i = 0; i < n; ++i) u1_[i] = y[i] + dt_ * f_[i];
    stage_noise(beta[1]);
    h_.rhs(u1_.data(), f_.data());
    for (std::size_t i = 0; i < n; ++i) u2_[i] = 0.75 * y[i] + 0.25 * (u1_[i] + dt_ * f_[i]);
    stage_noise(beta[2]);
    h_.rhs(u2_.data(), f_.data());
    for (std::size_t i = 0; i < n; ++i) y[i] = y[i] / 3.0 + 2.0 / 3.0 * (u2_[i] + dt_ * f_[i]);
    for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(y[i]))
            throw std::runtime_error("non-finite state after a stochastic step");
    if (after) after(y);
    ++steps_;
}

} // namespace granflow::continuum
