#include "shear_mode.hpp"

#include "engine.hpp"
#include "initial_state.hpp"
#include "line_fit.hpp"

#include "granflow/physics/gas_model.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace granflow::particle {

ShearModeDecay measure_shear_mode_decay(const ShearModeOptions& o) {
    if (!(o.amplitude > 0 && o.amplitude < 2) || !(o.fit_to > 0 && o.fit_to < o.fit_from) ||
        !(o.fit_from < 1) || o.n < 100)
        throw std::invalid_argument("shear mode decay: amplitude in (0, 2), 0 < fit_to < "
                                    "fit_from < 1 and at least 100 disks");
    const std::size_t N = o.n;
    const double n = physics::number_density(2, o.phi), L = std::sqrt(N / n);
    const double k = 2.0 * std::numbers::pi / L;
    Random rng(o.seed);
    auto r = random_positions<2>(N, L, rng);
    auto v = maxwellian_velocities<2>(N, 1.0, rng);
    const EngineOptions elastic; // alpha = 1
    {
        Engine<2> melt(L, r, v, elastic);
        melt.run_until_collisions(static_cast<std::uint64_t>(0.5 * o.melt * N));
        r = melt.positions();
        v = melt.velocities();
    }
    double e = 0.0;
    for (const auto& w : v) e += 0.5 * (w[0] * w[0] + w[1] * w[1]);
    const double to_unit_T = std::sqrt(N / e); // 2D: e = N T
    for (auto& w : v) {
        w[0] *= to_unit_T;
        w[1] *= to_unit_T;
    }
    for (std::size_t i = 0; i < N; ++i) {
        v[i][0] += o.amplitude * std::sin(k * r[i][1]);
        v[i][1] += o.amplitude * std::sin(k * r[i][0]);
    }
    Engine<2> gas(L, r, v, elastic);
    gas.reset_clock();
    // Sample every N/8 collisions (a sixteenth of a collision per particle).
    std::array<std::vector<double>, 2> s_fit, y_fit;
    std::array<bool, 2> done{};
    double s = 0.0, t_prev = 0.0, sqrt_T_prev = 1.0, T = 1.0;
    for (std::size_t sample = 0; !(done[0] && done[1]); ++sample) {
        if (sample > 0) gas.run_until_collisions(gas.collisions() + N / 8);
        const auto P = gas.positions();
        const auto V = gas.velocities();
        double A[2] = {0.0, 0.0}, ke = 0.0;
        for (std::size_t i = 0; i < N; ++i) {
            A[0] += V[i][0] * std::sin(k * P[i][1]);
            A[1] += V[i][1] * std::sin(k * P[i][0]);
            ke += 0.5 * (V[i][0] * V[i][0] + V[i][1] * V[i][1]);
        }
        A[0] *= 2.0 / N;
        A[1] *= 2.0 / N;
        T = ke / N - 0.25 * (A[0] * A[0] + A[1] * A[1]); // the modes' flow energy is not heat
        const double t = static_cast<double>(gas.time());
        s += 0.5 * (std::sqrt(T) + sqrt_T_prev) * (t - t_prev);
        t_prev = t;
        sqrt_T_prev = std::sqrt(T);
        for (int m = 0; m < 2; ++m) {
            if (done[m]) continue;
            const double a = A[m] / o.amplitude;
            if (a < o.fit_to) {
                done[m] = true;
            } else if (a < o.fit_from) {
                s_fit[m].push_back(s);
                y_fit[m].push_back(std::log(a));
            }
        }
        if (sample > 4000000) throw std::runtime_error("shear mode decay: the modes do not decay");
    }
    ShearModeDecay out;
    out.k = k;
    out.heating = T;
    for (int m = 0; m < 2; ++m) {
        if (s_fit[m].size() < 3)
            throw std::runtime_error("shear mode decay: fewer than 3 samples in the fit range");
        out.nu += -0.5 * line_fit(s_fit[m], y_fit[m]).slope / (k * k);
        out.points += s_fit[m].size();
    }
    const physics::GasModel enskog{2, 1.0, physics::TransportModel::elastic_enskog};
    out.nu_enskog = enskog.transport(n, 1.0).eta / n;
    return out;
}

ShearModeEnsemble measure_shear_mode_ensemble(const ShearModeOptions& options, int runs) {
    if (runs < 2) throw std::invalid_argument("shear mode decay: at least 2 runs");
    std::vector<double> ratio;
    ShearModeEnsemble out;
    for (int r = 0; r < runs; ++r) {
        ShearModeOptions o = options;
        o.seed = options.seed + static_cast<std::uint64_t>(r);
        const auto d = measure_shear_mode_decay(o);
        ratio.push_back(d.nu / d.nu_enskog);
        out.nu += d.nu / runs;
        out.nu_enskog = d.nu_enskog;
        out.k = d.k;
        out.max_heating = std::max(out.max_heating, d.heating);
    }
    double v = 0.0;
    for (double x : ratio) out.ratio += x / runs;
    for (double x : ratio) v += (x - out.ratio) * (x - out.ratio) / (runs - 1);
    out.ratio_standard_error = std::sqrt(v / runs);
    return out;
}

} // namespace granflow::particle
