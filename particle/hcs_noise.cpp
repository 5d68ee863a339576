#include "hcs_noise.hpp"

#include "engine.hpp"
#include "initial_state.hpp"
#include "line_fit.hpp"

#include "granflow/random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace granflow::particle {

namespace {

// Per sample, at k along x and along y: the transverse velocity w_perp (v_y at (k, 0), v_x at
// (0, k)), the density n and the longitudinal velocity w_par, each normalised to 1 at
// equipartition (n: to S(k) of the positions), and the temperature theta_k = sum_i (v_i^2/(2T) -
// 1) e^{-i k.r_i}/sqrt(N), which is sqrt(N) (dT/T)_k to linear order (2/d = 1 at equipartition).
using Mode = std::array<std::complex<double>, 8>; // w_perp x2, n x2, w_par x2, theta x2

// Temperature (sum v^2/(2N) in 2D) and the scaled modes of a state.
double sample_modes(const std::vector<Vec<2>>& r, const std::vector<Vec<2>>& v, double k, Mode& w) {
    const std::size_t N = r.size();
    double e = 0.0;
    std::array<std::complex<double>, 8> sum{};
    for (const auto& u : v) e += u[0] * u[0] + u[1] * u[1];
    const double T = e / (2.0 * static_cast<double>(N));
    for (std::size_t i = 0; i < N; ++i) {
        const double heat = (v[i][0] * v[i][0] + v[i][1] * v[i][1]) / (2.0 * T) - 1.0;
        const auto ex = std::polar(1.0, -k * r[i][0]), ey = std::polar(1.0, -k * r[i][1]);
        sum[0] += v[i][1] * ex;
        sum[1] += v[i][0] * ey;
        sum[2] += ex;
        sum[3] += ey;
        sum[4] += v[i][0] * ex;
        sum[5] += v[i][1] * ey;
        sum[6] += heat * ex;
        sum[7] += heat * ey;
    }
    const double velocity = 1.0 / std::sqrt(static_cast<double>(N) * T);
    const double density = 1.0 / std::sqrt(static_cast<double>(N));
    for (int m = 0; m < 8; ++m) w[m] = sum[m] * (m >= 2 && m != 4 && m != 5 ? density : velocity);
    return T;
}

// Velocities rescaled to T = 1 (the segments restart the engine there, so that no real-unit
// velocity underflows however far the gas cools).
void to_unit_temperature(std::vector<Vec<2>>& v) {
    double e = 0.0;
    for (const auto& u : v) e += u[0] * u[0] + u[1] * u[1];
    const double s = std::sqrt(2.0 * static_cast<double>(v.size()) / e);
    for (auto& u : v) {
        u[0] *= s;
        u[1] *= s;
    }
}

// Runs the gas in segments of at most 200 collisions per particle, each restarted at T = 1
// (T falls by at most e^{-200 zeta} in one), until `total` collisions per particle have run.
// segment(gas, part) runs one segment of at most `part` and returns how many it ran.
template <class Segment>
void run_in_segments(double L, std::vector<Vec<2>>& r, std::vector<Vec<2>>& v,
                     const EngineOptions& options, double total, Segment segment) {
    constexpr double kSegment = 200.0;
    for (double done = 0.0; done < total;) {
        to_unit_temperature(v);
        Engine<2> gas(L, r, v, options);
        const double ran = segment(gas, std::min(kSegment, total - done));
        r = gas.positions();
        v = gas.velocities();
        if (!(ran > 0.0)) break; // a remainder shorter than one sample
        done += ran;
    }
}

} // namespace

HcsNoise measure_hcs_noise(const HcsNoiseOptions& o) {
    if (o.n < 20 || !(o.phi > 0 && o.phi < 0.7) || !(o.alpha > 0 && o.alpha <= 1) ||
        !(o.sample > 0) || !(o.length >= 100 * o.sample) || !(o.relax >= 0) || !(o.melt >= 0) ||
        !(o.fit_to > 0 && o.fit_to < o.fit_from && o.fit_from < 1))
        throw std::invalid_argument("hcs noise: at least 20 disks, 0 < phi < 0.7, 0 < alpha <= 1,"
                                    " a run of at least 100 samples, 0 < fit_to < fit_from < 1");
    const std::size_t N = o.n;
    const double L = std::sqrt(static_cast<double>(N) * std::numbers::pi / (4.0 * o.phi));
    const double k = 2.0 * std::numbers::pi / L;
    const auto per_particle = [N](double c) {
        return static_cast<std::uint64_t>(std::llround(0.5 * c * static_cast<double>(N)));
    };
    Random rng(o.seed);
    auto r = random_positions<2>(N, L, rng);
    auto v = maxwellian_velocities<2>(N, 1.0, rng);
    {
        Engine<2> melt(L, r, v, EngineOptions{});
        melt.run_until_collisions(per_particle(o.melt));
        r = melt.positions();
        v = melt.velocities();
    }
    EngineOptions inelastic;
    inelastic.alpha = o.alpha;
    run_in_segments(L, r, v, inelastic, o.relax, [&](Engine<2>& gas, double part) {
        gas.run_until_collisions(per_particle(part)); // relax to the HCS
        return part;
    });

    std::vector<Mode> series;
    series.reserve(static_cast<std::size_t>(o.length / o.sample) + 1);
    double ln_T_drop = 0.0, s_total = 0.0, c_total = 0.0;
    run_in_segments(L, r, v, inelastic, o.length, [&](Engine<2>& gas, double part) {
        gas.reset_clock();
        double t_prev = 0.0, sqrt_T_prev = 1.0, T = 1.0;
        const auto steps = static_cast<long>(std::llround(part / o.sample));
        for (long s = 1; s <= steps; ++s) {
            gas.run_until_collisions(per_particle(static_cast<double>(s) * o.sample));
            Mode w;
            T = sample_modes(gas.positions(), gas.velocities(), k, w);
            series.push_back(w);
            const double t = static_cast<double>(gas.time());
            s_total += 0.5 * (std::sqrt(T) + sqrt_T_prev) * (t - t_prev); // ds = sqrt(T) dt
            t_prev = t;
            sqrt_T_prev = std::sqrt(T);
        }
        ln_T_drop += std::log(T);
        c_total += static_cast<double>(steps) * o.sample;
        return static_cast<double>(steps) * o.sample;
    });

    // C(lag) = Re <w(c) w*(c + lag)>, averaged over both modes.
    const std::size_t M = series.size();
    auto correlation = [&](std::size_t lag) {
        double c = 0.0;
        for (std::size_t i = 0; i + lag < M; ++i)
            for (int m = 0; m < 2; ++m)
                c += std::real(series[i][m] * std::conj(series[i + lag][m]));
        return c / (2.0 * static_cast<double>(M - lag));
    };
    const double c0 = correlation(0);
    double nn = 0.0, par = 0.0, tt = 0.0;
    for (const auto& w : series) {
        nn += (std::norm(w[2]) + std::norm(w[3])) / (2.0 * static_cast<double>(M));
        par += (std::norm(w[4]) + std::norm(w[5])) / (2.0 * static_cast<double>(M));
        tt += (std::norm(w[6]) + std::norm(w[7])) / (2.0 * static_cast<double>(M));
    }
    std::vector<double> x, y;
    for (std::size_t lag = 1; lag < M / 10; ++lag) {
        const double q = correlation(lag) / c0;
        if (q < o.fit_to) break;
        if (q < o.fit_from) {
            x.push_back(static_cast<double>(lag) * o.sample);
            y.push_back(std::log(q));
        }
        if (lag + 1 >= M / 10)
            throw std::runtime_error("hcs noise: the transverse mode does not relax within a tenth "
                                     "of the run (an unstable box, k below k_perp*, or too short "
                                     "a run)");
    }
    if (x.size() < 3)
        throw std::runtime_error("hcs noise: fewer than 3 lags in the fit range (sample more "
                                 "often)");
    const auto fit = line_fit(x, y);
    HcsNoise out;
    out.k = k;
    out.s_perp = c0; // w is normalised by sqrt(N T): 1 at equipartition
    out.s_nn = nn;
    out.s_par = par;
    out.s_tt = tt;
    out.lambda = -fit.slope;
    out.intercept = std::exp(fit.intercept);
    out.zeta = -ln_T_drop / c_total;
    out.ratio = out.lambda * out.s_perp / (out.lambda + 0.5 * out.zeta);
    out.collision_rate = c_total / s_total;
    out.nu = (out.lambda + 0.5 * out.zeta) * out.collision_rate / (k * k);
    out.samples = M;
    return out;
}

HcsNoiseEnsemble measure_hcs_noise_ensemble(const HcsNoiseOptions& options, int runs,
                                            const std::function<void(int)>& on_run) {
    if (runs < 2) throw std::invalid_argument("hcs noise: at least 2 runs");
    std::vector<HcsNoise> all;
    for (int i = 0; i < runs; ++i) {
        HcsNoiseOptions o = options;
        o.seed = options.seed + static_cast<std::uint64_t>(i);
        all.push_back(measure_hcs_noise(o));
        if (on_run) on_run(i + 1);
    }
    HcsNoiseEnsemble e;
    e.runs = runs;
    const double R = runs;
    auto mean_se = [&](auto get, double& mean, double& se) {
        mean = 0.0;
        for (const auto& h : all) mean += get(h) / R;
        double var = 0.0;
        for (const auto& h : all) var += (get(h) - mean) * (get(h) - mean) / (R - 1);
        se = std::sqrt(var / R);
    };
    double unused = 0.0;
    mean_se([](const HcsNoise& h) { return h.ratio; }, e.mean.ratio, e.ratio_se);
    mean_se([](const HcsNoise& h) { return h.s_perp; }, e.mean.s_perp, e.s_perp_se);
    mean_se([](const HcsNoise& h) { return h.nu; }, e.mean.nu, e.nu_se);
    mean_se([](const HcsNoise& h) { return h.lambda; }, e.mean.lambda, e.lambda_se);
    mean_se([](const HcsNoise& h) { return h.s_nn; }, e.mean.s_nn, e.s_nn_se);
    mean_se([](const HcsNoise& h) { return h.s_par; }, e.mean.s_par, e.s_par_se);
    mean_se([](const HcsNoise& h) { return h.s_tt; }, e.mean.s_tt, e.s_tt_se);
    mean_se([](const HcsNoise& h) { return h.intercept; }, e.mean.intercept, unused);
    mean_se([](const HcsNoise& h) { return h.zeta; }, e.mean.zeta, unused);
    mean_se([](const HcsNoise& h) { return h.collision_rate; }, e.mean.collision_rate, unused);
    e.mean.k = all.front().k;
    e.mean.samples = all.front().samples;
    return e;
}

} // namespace granflow::particle
