#include "engine.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include "collision_rule.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <stdexcept>

#if defined(__AVX512F__)
#include <immintrin.h>
// GCC 12's AVX-512 headers start masked operations from _mm512_undefined_pd(), which
// -Wmaybe-uninitialized reports at every inlined call; the values are never read.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace granflow::particle {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Cell width when the scene leaves it open. Wider cells mean fewer crossings but more
// candidates per prediction; with the vectorised prediction eight candidates cost about what
// one does, so in 2D the best width is the widest with 4 slots a cell (just under sqrt(2)
// sigma), and in dilute gases about one particle a cell (measured on dilute_large, phi = 0.05:
// w = 4 beats w = 3 by 10% and w = 2 by 30%). In 3D, sigma (8 slots) at phi = 0.25.
// Measured with tests/bench/particle_bench and the paper scenes.
template <int D>
double automatic_cell_width(double n, double L) {
    if constexpr (D == 2) {
        const double one_per_cell = std::sqrt(1.0 / n);
        if (one_per_cell > 2.0) return one_per_cell;
        return L / std::ceil(L / 1.414); // the widest cells below sqrt(2) that tile the box
    }
    return std::max(1.0, std::cbrt(0.5 / n));
}

// The widest cells the automatic choice may grow to: about 24 candidates (three vector
// batches) per full prediction at the mean density.
template <int D>
double widest_cell_width(double n) {
    if constexpr (D == 2) return std::sqrt(24.0 / (9.0 * n));
    return std::cbrt(24.0 / (27.0 * n));
}
} // namespace

template <int D>
Engine<D>::Engine(double L, const std::vector<Vec<D>>& positions,
                  const std::vector<Vec<D>>& velocities, const EngineOptions& options)
    : alpha_(options.alpha), tc_real_(options.tc), tc_relative_(options.tc_relative),
      walls_(options.walls), wall_temperature_(options.wall_temperature),
      wall_rng_(options.wall_seed), rescale_factor_(options.rescale_factor),
      sort_interval_(options.sort_interval) {
    const std::size_t n = positions.size();
    if (n < 2 || velocities.size() != n)
        throw std::invalid_argument("engine needs at least 2 particles with one velocity each");
    if (!(alpha_ > 0.0 && alpha_ <= 1.0))
        throw std::invalid_argument("alpha = " + std::to_string(alpha_) + " outside (0, 1]");
    if (!(rescale_factor_ > 1.0)) throw std::invalid_argument("rescale_factor must exceed 1");
    // Across walls the engine's box is one sigma longer than the gas: the centres stay in
    // [0.5, L - 0.5] and the last sigma is an empty gap no pair can reach across.
    std::array<double, D> sides{};
    for (int k = 0; k < D; ++k) sides[k] = L + (walls_[static_cast<std::size_t>(k)] ? 1.0 : 0.0);
    double density = static_cast<double>(n) / std::pow(L, D);
    omega_unit_ = physics::collision_frequency(D, density, 1.0);
    double width = options.cell_width;
    adaptive_cells_ = width <= 0.0;
    const double shortest = *std::min_element(sides.begin(), sides.end());
    if (adaptive_cells_)
        width = std::min(automatic_cell_width<D>(density, shortest), shortest / 3.0 / (1.0 + 1e-8));
    base_cell_width_ = width;
    widest_cell_width_ =
        std::max(width, std::min(widest_cell_width<D>(density), shortest / 3.0 / (1.0 + 1e-8)));
    box_ = PeriodicBox<D>(sides, width);
    if (sort_interval_ == 0.0) {
        // Storage order matters only once the particles no longer fit in cache.
        sort_interval_ = n * sizeof(Particle) > (std::size_t{2} << 20) ? 25.0 : -1.0;
    }
    // Prefetching pays once the records outgrow the caches; below, the lines are mostly at
    // hand and the address arithmetic is pure cost. Measured, one core, prefetching against
    // none: 2D phi = 0.245: +10% per collision at N = 5000, +6% at 20000, -18% at 40000, -35%
    // at 10^5, -45% at 10^6; 3D phi = 0.25-0.45: +4% at N = 32000 (2.6 MB of records), -25% at
    // 10^5 (8 MB). A 3D event searches three times the cells, so its own work hides more of
    // the latency (docs/particle_engine.md).
    prefetch_ = n * sizeof(Particle) > (std::size_t{D == 2 ? 2 : 4} << 20);

    particles_.resize(n);
    id_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        Particle& p = particles_[i];
        for (int k = 0; k < D; ++k) {
            p.r[k] = box_.wrap(positions[i][k], k);
            p.v[k] = velocities[i][k];
        }
        p.t = 0.0;
        p.collisions = 0;
        p.cell = 0;
        p.coll_time = kInf;
        p.coll_partner = -1;
        p.coll_partner_collisions = 0;
        id_[i] = static_cast<std::int32_t>(i);
    }
    if (tc_real_ > 0.0) last_collision_.assign(n, -kInf);
    crossing_axis_.assign(n, 0);
    calendar_.resize(n);
    refresh_energy();
    energy_at_rescale_ = kinetic_energy_scaled_;
    ln_initial_energy_ = std::log(kinetic_energy_scaled_);
    rebuild();
    reset_clock();
}

template <int D>
void Engine<D>::reset_clock() {
    rebase_clock(1.0);
    time_offset_ = 0.0L;
    refresh_energy();
    ln_initial_energy_ = std::log(kinetic_energy_scaled_) - 2.0 * ln_velocity_scale_;
    stats_ = EngineStatistics{};
    virial_ = 0.0;
    window_collisions_ = 0;
    window_crossings_ = 0;
    next_adapt_ = particles_.size() / 2;
    next_sort_ = sort_interval_ > 0.0
                     ? static_cast<std::uint64_t>(sort_interval_ * 0.5 * particles_.size())
                     : std::numeric_limits<std::uint64_t>::max();
}

template <int D>
void Engine<D>::advance(Particle& p) const {
    const double dt = now_ - p.t;
    for (int k = 0; k < D; ++k) p.r[k] += p.v[k] * dt;
    p.t = now_;
}

// Copies the slot blocks of the cells at offsets lo..hi around `home` into candidates_;
// returns how many are real particles (the copy is branch-free, only counts are summed). The
// grid, the slot array and the stride are read once into locals: through the members, every
// store into candidates_ (which might alias them, for all the compiler knows) made it reload
// them for the next cell (engine_ab: B/A 0.91 at 3D N = 32000, phi = 0.45, 0.95 at phi = 0.25,
// 0.97 for the hcs_fig1 gas, 0.90 at 2D N = 10^6).
template <int D>
int Engine<D>::gather(const std::array<int, D>& home, const std::array<int, D>& lo,
                      const std::array<int, D>& hi) {
    const std::array<int, D> nc = box_.cells;
    const std::int32_t* const slots = cells_.slots(0);
    const int stride = cells_.stride();
    std::int32_t* const out = candidates_.data();
    auto wrap = [&nc](int c, int k) { return c < 0 ? c + nc[k] : (c >= nc[k] ? c - nc[k] : c); };
    auto walk = [&](auto copy) {
        int n = 0;
        auto take = [&](std::int32_t cell) {
            n += copy(slots + static_cast<std::ptrdiff_t>(cell) * stride, out + n);
        };
        if constexpr (D == 2) {
            for (int oy = lo[1]; oy <= hi[1]; ++oy) {
                const int row = wrap(home[1] + oy, 1) * nc[0];
                for (int ox = lo[0]; ox <= hi[0]; ++ox) take(row + wrap(home[0] + ox, 0));
            }
        } else {
            for (int oz = lo[2]; oz <= hi[2]; ++oz) {
                const int plane = wrap(home[2] + oz, 2) * nc[1];
                for (int oy = lo[1]; oy <= hi[1]; ++oy) {
                    const int row = (plane + wrap(home[1] + oy, 1)) * nc[0];
                    for (int ox = lo[0]; ox <= hi[0]; ++ox) take(row + wrap(home[0] + ox, 0));
                }
            }
        }
        return n;
    };
    if (stride == 4)
        return walk(
            [](const std::int32_t* s, std::int32_t* o) { return CellList::copy_block<4>(s, o); });
    if (stride == 8)
        return walk(
            [](const std::int32_t* s, std::int32_t* o) { return CellList::copy_block<8>(s, o); });
    return walk([stride](const std::int32_t* s, std::int32_t* o) {
        return CellList::copy_block(s, o, stride);
    });
}

// Earliest collision of i (at now_) with the gathered candidates, written without branches on
// the data so that the unpredictable outcomes cost no mispredictions. Rules per pair:
//  - approaching (r.v < 0) is required: receding pairs (and i itself, r = v = 0) never collide;
//  - in contact or overlapping by round-off (r^2 <= sigma^2) and approaching: collide now;
//  - otherwise the smaller root of |r + v t|^2 = sigma^2, in its cancellation-free form;
//  - a pair whose collision lies after j's own predicted collision is left to j, which
//    rescans its whole neighbourhood by then.
// GCC 12's reductions (_mm512_reduce_min_pd and the like) start from _mm256_undefined_pd(),
// which -Wuninitialized reports; the values are never read.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
template <int D>
void Engine<D>::earliest_collision(std::int32_t i, int candidates, double& best_time,
                                   std::int32_t& best_partner) {
    const Particle& a = particles_[static_cast<std::size_t>(i)];
    std::array<double, D> L = box_.L, inv_L{};
    for (int k = 0; k < D; ++k) inv_L[k] = 1.0 / L[k];
    const double now = now_;
    const Particle* base = particles_.data();
    const std::int32_t* cand = candidates_.data();
#if defined(__AVX512F__)
    // Eight candidates at a time. Each candidate's leading 2D + 2 doubles (r, v, t, coll_time)
    // are loaded as one vector and the eight are transposed into one vector per field: 8 loads
    // and ~22 shuffles instead of 2D + 2 gathers, which cost about twice as much on this core.
    constexpr int stride = static_cast<int>(sizeof(Particle) / sizeof(double));
    static_assert(sizeof(Particle) % sizeof(double) == 0);
    static_assert(offsetof(Particle, r) == 0 && offsetof(Particle, v) == D * sizeof(double) &&
                  offsetof(Particle, t) == 2 * D * sizeof(double) &&
                  offsetof(Particle, coll_time) == (2 * D + 1) * sizeof(double));
    constexpr int fields = 2 * D + 2;
    constexpr __mmask8 field_mask = static_cast<__mmask8>((1u << fields) - 1u);
    const double* data = reinterpret_cast<const double*>(base);
    const __m512d vnow = _mm512_set1_pd(now);
    const __m512d half = _mm512_set1_pd(0.5), one = _mm512_set1_pd(1.0), zero = _mm512_setzero_pd();
    const __m512d inf = _mm512_set1_pd(kInf);
    const __m512i pair_lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
    const __m512i pair_hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
    const __m512i half_lo = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11);
    const __m512i half_hi = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
    const __m512i lane_index = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
    __m512d lane_best = inf;
    __m512i lane_from = _mm512_setzero_si512();
    for (int c0 = 0; c0 < candidates; c0 += 8) {
        const int lanes = std::min(8, candidates - c0);
        const __mmask8 live = static_cast<__mmask8>((1u << lanes) - 1u);
        __m512d row[8];
        for (int k = 0; k < 8; ++k) // lanes past the end read nothing (mask 0) and hold zeros
            row[k] = _mm512_maskz_loadu_pd(k < lanes ? field_mask : 0,
                                           data + (k < lanes ? cand[c0 + k] * stride : 0));
        // row[k][f] -> field[f][k]: pairs, then 128-bit pairs, then 256-bit halves.
        __m512d t[8], u[8], field[8];
        for (int k = 0; k < 8; k += 2) {
            t[k] = _mm512_unpacklo_pd(row[k], row[k + 1]);
            t[k + 1] = _mm512_unpackhi_pd(row[k], row[k + 1]);
        }
        for (int k = 0; k < 8; k += 4)
            for (int m = 0; m < 2; ++m) {
                u[k + m] = _mm512_permutex2var_pd(t[k + m], pair_lo, t[k + 2 + m]);
                u[k + 2 + m] = _mm512_permutex2var_pd(t[k + m], pair_hi, t[k + 2 + m]);
            }
        for (int f = 0; f < 4; ++f) {
            field[f] = _mm512_permutex2var_pd(u[f], half_lo, u[4 + f]);
            field[f + 4] = _mm512_permutex2var_pd(u[f], half_hi, u[4 + f]);
        }
        const __m512d tb = field[2 * D];
        const __m512d dtj = _mm512_sub_pd(vnow, tb);
        __m512d bdot = zero, r2 = zero, v2 = zero;
        for (int k = 0; k < D; ++k) {
            const __m512d rb = field[k], vb = field[D + k];
            __m512d dr = _mm512_sub_pd(_mm512_set1_pd(a.r[k]), _mm512_fmadd_pd(vb, dtj, rb));
            const __m512d wraps =
                _mm512_roundscale_pd(_mm512_fmadd_pd(dr, _mm512_set1_pd(inv_L[k]), half),
                                     _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
            dr = _mm512_fnmadd_pd(_mm512_set1_pd(L[k]), wraps, dr);
            const __m512d dv = _mm512_sub_pd(_mm512_set1_pd(a.v[k]), vb);
            bdot = _mm512_fmadd_pd(dr, dv, bdot);
            r2 = _mm512_fmadd_pd(dr, dr, r2);
            v2 = _mm512_fmadd_pd(dv, dv, v2);
        }
        const __m512d cgap = _mm512_sub_pd(r2, one);
        const __m512d disc = _mm512_fmsub_pd(bdot, bdot, _mm512_mul_pd(v2, cgap));
        const __m512d root =
            _mm512_div_pd(cgap, _mm512_sub_pd(_mm512_sqrt_pd(_mm512_max_pd(disc, zero)), bdot));
        const __mmask8 touching = _mm512_cmp_pd_mask(cgap, zero, _CMP_LE_OQ);
        const __m512d t_hit = _mm512_add_pd(vnow, _mm512_mask_blend_pd(touching, root, zero));
        __mmask8 hit = live & _mm512_cmp_pd_mask(bdot, zero, _CMP_LT_OQ) &
                       (touching | _mm512_cmp_pd_mask(disc, zero, _CMP_GT_OQ)) &
                       _mm512_cmp_pd_mask(t_hit, field[2 * D + 1], _CMP_LE_OQ);
        const __m512d when = _mm512_mask_blend_pd(hit, inf, t_hit);
        if constexpr (D == 2) {
            // Usually one batch: its earliest, the first lane among equals, taken only if
            // strictly earlier than the best so far. This replaced a store of the times and a
            // scalar pass over them (engine_ab, N = 20000: B/A 0.95-0.98 with alpha = 0.975;
            // the lane-by-lane reduction below is 2 % slower here).
            const double earliest = _mm512_reduce_min_pd(when);
            const auto first = static_cast<unsigned>(std::countr_zero(static_cast<unsigned>(
                _mm512_cmp_pd_mask(when, _mm512_set1_pd(earliest), _CMP_EQ_OQ))));
            const bool better = earliest < best_time;
            best_time = better ? earliest : best_time;
            best_partner = better ? cand[c0 + static_cast<int>(first & 7u)] : best_partner;
        } else {
            // About three batches: each lane keeps its earliest time and the candidate it came
            // from (strictly earlier replaces, so the first of equal times stays), reduced once
            // after the loop (N = 32000, phi = 0.45: B/A 0.93-0.96; a reduction per batch, as
            // in 2D, was 9 % slower than the scalar pass).
            const __mmask8 earlier = _mm512_cmp_pd_mask(when, lane_best, _CMP_LT_OQ);
            lane_best = _mm512_mask_mov_pd(lane_best, earlier, when);
            lane_from = _mm512_mask_mov_epi64(lane_from, earlier,
                                              _mm512_add_epi64(_mm512_set1_epi64(c0), lane_index));
        }
    }
    if constexpr (D == 3) {
        // The earliest over the lanes, the lowest candidate position among equals: the first
        // candidate with the least time, taken only if strictly earlier than the best so far.
        const double earliest = _mm512_reduce_min_pd(lane_best);
        const __mmask8 at_earliest =
            _mm512_cmp_pd_mask(lane_best, _mm512_set1_pd(earliest), _CMP_EQ_OQ);
        const std::int64_t from = _mm512_mask_reduce_min_epi64(at_earliest, lane_from);
        const bool better = earliest < best_time;
        best_time = better ? earliest : best_time;
        best_partner = better ? cand[from] : best_partner;
    }
#else
    double* times = candidate_times_.data();
    // Pass 1, free of control flow so that it vectorises (gathers) where the target allows:
    // the collision time with every candidate, or +infinity.
    for (int c = 0; c < candidates; ++c) {
        const Particle& b = base[cand[c]];
        const double dtj = now - b.t;
        double bdot = 0.0, r2 = 0.0, v2 = 0.0;
        for (int k = 0; k < D; ++k) {
            double dr = a.r[k] - (b.r[k] + b.v[k] * dtj);
            dr -= L[k] * std::floor(dr * inv_L[k] + 0.5); // minimum image
            const double dv = a.v[k] - b.v[k];
            bdot += dr * dv;
            r2 += dr * dr;
            v2 += dv * dv;
        }
        const double cgap = r2 - 1.0;
        const double disc = bdot * bdot - v2 * cgap;
        const double root = cgap / (-bdot + std::sqrt(std::max(disc, 0.0)));
        const bool touching = cgap <= 0.0;
        const double t = now + (touching ? 0.0 : root);
        const bool hit = (bdot < 0.0) & (touching | (disc > 0.0)) & (t <= b.coll_time);
        times[c] = hit ? t : kInf;
    }
    // Pass 2: the earliest, branch-free.
    for (int c = 0; c < candidates; ++c) {
        const bool better = times[c] < best_time;
        best_time = better ? times[c] : best_time;
        best_partner = better ? cand[c] : best_partner;
    }
#endif
}
#pragma GCC diagnostic pop

// Best collision of i with the cells at offsets lo..hi around its cell `home`; with
// keep_current the stored prediction stands unless a candidate beats it (after a crossing the
// old neighbourhood's best is still valid, or harmlessly stale). Then the next crossing, and
// the calendar entry.
template <int D>
void Engine<D>::predict(std::int32_t i, const std::array<int, D>& home,
                        const std::array<int, D>& lo, const std::array<int, D>& hi,
                        bool keep_current) {
    Particle& p = particles_[static_cast<std::size_t>(i)];
    const int n = gather(home, lo, hi);
    double best_time = keep_current ? p.coll_time : kInf;
    std::int32_t best_partner = keep_current ? p.coll_partner : -1;
    earliest_collision(i, n, best_time, best_partner);
    if (!keep_current || best_partner != p.coll_partner || best_time != p.coll_time) {
        p.coll_time = best_time;
        p.coll_partner = best_partner;
        p.coll_partner_collisions =
            best_partner >= 0 ? particles_[static_cast<std::size_t>(best_partner)].collisions : 0;
    }
    calendar_.update(i, std::min(p.coll_time, predict_crossing(i, home).time));
}

template <int D>
void Engine<D>::predict_all_neighbours(std::int32_t i) {
    std::array<int, D> lo, hi;
    lo.fill(-1);
    hi.fill(1);
    predict(i, box_.coords_of_cell(particles_[static_cast<std::size_t>(i)].cell), lo, hi, false);
}

template <int D>
typename Engine<D>::Crossing Engine<D>::predict_crossing(std::int32_t i,
                                                         const std::array<int, D>& home) {
    const Particle& p = particles_[static_cast<std::size_t>(i)];
    Crossing best{kInf, 0, 0};
    for (int k = 0; k < D; ++k) {
        const bool up = p.v[k] > 0.0;
        const double wall = (home[k] + (up ? 1 : 0)) * box_.cell_width[k];
        double dt = (wall - p.r[k]) / p.v[k]; // +-inf or NaN when v = 0: never chosen
        dt = dt > 0.0 ? dt : 0.0;             // already past the wall by round-off: now
        const double t = p.v[k] != 0.0 ? now_ + dt : kInf;
        const bool earlier = t < best.time;
        best.time = earlier ? t : best.time;
        best.dim = earlier ? k : best.dim;
        best.dir = earlier ? (up ? 1 : -1) : best.dir;
    }
    {
        // Walls at 0.5 and L - 0.5 (centres; L + 1 the engine's side across walls); dir = +-2
        // marks a wall, not a cell boundary.
        for (int k = 0; k < D; ++k) {
            if (!walls_[static_cast<std::size_t>(k)] || p.v[k] == 0.0) continue;
            const bool up = p.v[k] > 0.0;
            const double at = up ? box_.L[k] - 1.5 : 0.5;
            double dt = (at - p.r[k]) / p.v[k];
            dt = dt > 0.0 ? dt : 0.0;
            if (now_ + dt < best.time) best = Crossing{now_ + dt, k, up ? 2 : -2};
        }
    }
    crossing_axis_[static_cast<std::size_t>(i)] =
        static_cast<std::uint8_t>(best.dim * 8 + best.dir + 2);
    return best;
}

template <int D>
typename Engine<D>::Crossing Engine<D>::crossing_of(std::int32_t i, double time) const {
    const int code = crossing_axis_[static_cast<std::size_t>(i)];
    return Crossing{time, code >> 3, (code & 7) - 2};
}

template <int D>
void Engine<D>::collide(std::int32_t i, std::int32_t j) {
    Particle& a = particles_[i];
    Particle& b = particles_[j];
    if (prefetch_) { // the partner's neighbourhood, while the velocities are updated and i predicts
        std::array<int, D> lo, hi;
        lo.fill(-1);
        hi.fill(1);
        prefetch_cells(box_.coords_of_cell(b.cell), lo, hi);
    }
    advance(a);
    advance(b);
    const Vec<D> sep = box_.separation(a.r, b.r);
    double alpha = alpha_;
    if (!last_collision_.empty()) {
        // A fixed real duration shrinks in the scaled clock as the gas cools; a relative one
        // is tc mean free times at the current temperature (both clocks see the same ratio).
        const double tc_scaled =
            tc_relative_
                ? tc_real_ / (omega_unit_ * std::sqrt(2.0 * kinetic_energy_scaled_ /
                                                      (D * static_cast<double>(particles_.size()))))
                : tc_real_ / static_cast<double>(velocity_scale_);
        if (tc_model_makes_elastic(now_, last_collision_[i], last_collision_[j], tc_scaled)) {
            alpha = 1.0;
            ++stats_.tc_collisions;
        }
        last_collision_[i] = now_;
        last_collision_[j] = now_;
    }
    if (dot<D>(sep, sep) < 1.0 - 1e-12) ++stats_.contact_collisions;
    const CollisionResult res = apply_collision<D>(sep, a.v, b.v, alpha);
    kinetic_energy_scaled_ -= res.energy_loss;
    virial_ += res.virial / static_cast<double>(velocity_scale_);
    ++a.collisions;
    ++b.collisions;
    ++stats_.collisions;
    predict_all_neighbours(i);
    predict_all_neighbours(j);
}

// Specular reflection: the normal velocity changes sign. Partners' predictions with this
// particle become stale through its collision count, as after a collision.
template <int D>
void Engine<D>::wall(std::int32_t i, const Crossing& x) {
    Particle& p = particles_[i];
    advance(p);
    p.r[x.dim] = x.dir > 0 ? box_.L[x.dim] - 1.5 : 0.5;
    const double s_real = static_cast<double>(velocity_scale_);
    const double vn_before = p.v[x.dim];
    double e_before = 0.0;
    for (int k = 0; k < D; ++k) e_before += p.v[k] * p.v[k];
    const std::size_t w = 2 * static_cast<std::size_t>(x.dim) + (x.dir > 0 ? 1 : 0);
    if (wall_temperature_[w] > 0.0) {
        // Re-emission from the Maxwell flux at T_w (in the scaled velocities, T_w s^2): the
        // normal speed is Rayleigh, sqrt(-2 T ln U), pointing inward; tangential ones normal.
        const double s = static_cast<double>(velocity_scale_);
        const double sd = std::sqrt(wall_temperature_[w]) * s;
        double before = 0.0, after = 0.0;
        for (int k = 0; k < D; ++k) before += p.v[k] * p.v[k];
        for (int k = 0; k < D; ++k) {
            if (k == x.dim) {
                const double u = 1.0 - wall_rng_.uniform(); // (0, 1]
                const double speed = sd * std::sqrt(-2.0 * std::log(u));
                p.v[k] = x.dir > 0 ? -speed : speed;
            } else {
                p.v[k] = sd * wall_rng_.normal();
            }
            after += p.v[k] * p.v[k];
        }
        kinetic_energy_scaled_ += 0.5 * (after - before);
        stats_.wall_heat += 0.5 * (after - before) / (s * s);
    } else {
        p.v[x.dim] = -p.v[x.dim];
    }
    double e_after = 0.0;
    for (int k = 0; k < D; ++k) e_after += p.v[k] * p.v[k];
    stats_.wall_energy[w] += 0.5 * (e_after - e_before) / (s_real * s_real);
    stats_.wall_impulse[w] += (p.v[x.dim] - vn_before) / s_real;
    ++p.collisions;
    ++stats_.wall_hits;
    predict_all_neighbours(i);
}

template <int D>
void Engine<D>::cross(std::int32_t i, const Crossing& x) {
    Particle& p = particles_[i];
    if (x.dir == 2 || x.dir == -2) {
        wall(i, x);
        return;
    }
    advance(p);
    auto c = box_.coords_of_cell(p.cell);
    c[x.dim] += x.dir;
    if (c[x.dim] < 0) {
        c[x.dim] += box_.cells[x.dim];
        p.r[x.dim] += box_.L[x.dim];
    } else if (c[x.dim] >= box_.cells[x.dim]) {
        c[x.dim] -= box_.cells[x.dim];
        p.r[x.dim] -= box_.L[x.dim];
    }
    cells_.remove(p.cell, i);
    p.cell = box_.cell_of_coords(c);
    cells_.insert(p.cell, i);
    ++stats_.cell_crossings;
    // Only the slab of cells that just became adjacent: offset `dir` along `dim`.
    std::array<int, D> lo, hi;
    lo.fill(-1);
    hi.fill(1);
    lo[x.dim] = hi[x.dim] = x.dir;
    predict(i, c, lo, hi, true);
}

// The event loop is bound by memory latency once the particles no longer fit in the caches:
// events follow each other in time, not in space, so each one starts with cold lines, and a
// prefetch issued when its event starts comes too late. So events are prefetched in stages,
// several events ahead (prefetch_ahead below), and prefetch_cells fetches a block's slot rows.
template <int D>
[[gnu::always_inline]] inline void Engine<D>::prefetch_cells(const std::array<int, D>& home,
                                                             const std::array<int, D>& lo,
                                                             const std::array<int, D>& hi) const {
    const auto& nc = box_.cells;
    auto wrap = [&nc](int c, int k) { return c < 0 ? c + nc[k] : (c >= nc[k] ? c - nc[k] : c); };
    const int x0 = wrap(home[0] + lo[0], 0), x1 = wrap(home[0] + hi[0], 0);
    auto row = [&](int base) { // a row's first and last cell: the lines between come with them
        __builtin_prefetch(cells_.slots(base + x0));
        __builtin_prefetch(cells_.slots(base + x1));
    };
    if constexpr (D == 2) {
        for (int o = lo[1]; o <= hi[1]; ++o) row(wrap(home[1] + o, 1) * nc[0]);
    } else {
        for (int oz = lo[2]; oz <= hi[2]; ++oz)
            for (int oy = lo[1]; oy <= hi[1]; ++oy)
                row((wrap(home[2] + oz, 2) * nc[1] + wrap(home[1] + oy, 1)) * nc[0]);
    }
}

// The cells particle i's next event (at `time`) will search, as offsets from its present
// cell: the 3^D block for a collision, a stale event or a wall; for a cell crossing (true) the
// cell it enters and the slab beyond.
template <int D>
[[gnu::always_inline]] inline bool Engine<D>::search_block(std::int32_t i, double time,
                                                           std::array<int, D>& lo,
                                                           std::array<int, D>& hi) const {
    lo.fill(-1);
    hi.fill(1);
    if (particles_[static_cast<std::size_t>(i)].coll_time > time) {
        const Crossing x = crossing_of(i, time);
        if (x.dir == 1 || x.dir == -1) {
            lo[x.dim] = std::min(x.dir, 2 * x.dir);
            hi[x.dim] = std::max(x.dir, 2 * x.dir);
            return true;
        }
    }
    return false;
}

// Stage 2 of prefetch_ahead: the slot rows event e will search, its particle's time in the
// calendar and, for a collision, its partner's record, crossing and time.
template <int D>
[[gnu::always_inline]] inline void Engine<D>::prefetch_search(const EventCalendar::Entry& e) const {
    const Particle& q = particles_[static_cast<std::size_t>(e.index)];
    calendar_.prefetch_path(e.index);
    std::array<int, D> lo, hi;
    if (search_block(e.index, e.time, lo, hi)) {
        __builtin_prefetch(cells_.slots(q.cell), 1); // it leaves this cell
    } else if (q.coll_partner >= 0) {
        __builtin_prefetch(&particles_[static_cast<std::size_t>(q.coll_partner)]);
        __builtin_prefetch(&crossing_axis_[static_cast<std::size_t>(q.coll_partner)]);
        calendar_.prefetch_path(q.coll_partner);
    }
    prefetch_cells(box_.coords_of_cell(q.cell), lo, hi);
}

// Stage 1: the records of the candidates event e will test, read from the slot rows stage 2
// fetched one event ago (for a crossing the slab beyond the cell it enters), and for a
// collision the partner's slot rows (its record arrived one event ago).
template <int D>
[[gnu::always_inline]] inline void Engine<D>::prefetch_candidates(const EventCalendar::Entry& e) {
    const Particle& q = particles_[static_cast<std::size_t>(e.index)];
    std::array<int, D> lo, hi;
    if (search_block(e.index, e.time, lo, hi)) {
        const Crossing x = crossing_of(e.index, e.time);
        lo[x.dim] = hi[x.dim] = 2 * x.dir;
    } else if (q.coll_partner >= 0) {
        prefetch_cells(
            box_.coords_of_cell(particles_[static_cast<std::size_t>(q.coll_partner)].cell), lo, hi);
    }
    const int n = gather(box_.coords_of_cell(q.cell), lo, hi);
    for (int k = 0; k < n; ++k)
        __builtin_prefetch(&particles_[static_cast<std::size_t>(candidates_[k])]);
}

// Three events in flight besides the present one, each a stage further: while event n runs,
// the records of event n + 3 are fetched, event n + 2's slot rows and partner, and event
// n + 1's candidates. Each stage reads only lines the stage before fetched one event ago, so
// no prefetch waits on memory. Measured at N = 10^6 (2D, phi = 0.245) against two events in
// flight (all the tree calendar could name cheaply): 1120-1480 against 1400-1640 ns per
// collision; one more stage (the partner's candidates too) gained nothing. Off below a few
// MiB of records, where the lines are at hand anyway (constructor).
template <int D>
[[gnu::always_inline]] inline void Engine<D>::prefetch_ahead() {
    if (const EventCalendar::Entry e = calendar_.ahead(1); e.index >= 0) prefetch_candidates(e);
    if (const EventCalendar::Entry e = calendar_.ahead(2); e.index >= 0) prefetch_search(e);
    if (const EventCalendar::Entry e = calendar_.ahead(3); e.index >= 0) {
        __builtin_prefetch(&particles_[static_cast<std::size_t>(e.index)]);
        __builtin_prefetch(&crossing_axis_[static_cast<std::size_t>(e.index)]);
    }
}

template <int D>
bool Engine<D>::run_until_collisions(std::uint64_t target) {
    while (stats_.collisions < target) {
        const EventCalendar::Entry e = calendar_.pop();
        if (e.time == kInf) return false;
        now_ = e.time;
        const std::int32_t i = e.index;
        if (prefetch_) prefetch_ahead();
        const Particle& p = particles_[i];
        if (p.coll_time <= e.time) {
            const std::int32_t j = p.coll_partner;
            if (particles_[j].collisions != p.coll_partner_collisions) {
                ++stats_.stale_events;
                advance(particles_[i]);
                predict_all_neighbours(i);
                continue;
            }
            collide(i, j);
            if (kinetic_energy_scaled_ * rescale_factor_ < energy_at_rescale_) rescale_velocities();
            if (adaptive_cells_ && stats_.collisions >= next_adapt_) adapt_cell_width();
            if (stats_.collisions >= next_sort_) {
                rebuild();
                next_sort_ += static_cast<std::uint64_t>(sort_interval_ * 0.5 * particles_.size());
            }
        } else {
            cross(i, crossing_of(i, e.time));
        }
    }
    return true;
}

// Automatic cells follow the state of the gas. Once a flow carries the particles much faster
// than their thermal motion (the late shearing state, or a cold gas in clusters), crossings
// outnumber collisions and each collision costs several crossings; wider cells then pay. The
// width grows by 1.5 while crossings exceed 3 per collision, up to about 24 candidates per
// prediction, and shrinks back (never below the initial choice) below 0.5, measured over each
// tau unit.
template <int D>
void Engine<D>::adapt_cell_width() {
    const double collisions = static_cast<double>(stats_.collisions - window_collisions_);
    const double crossings = static_cast<double>(stats_.cell_crossings - window_crossings_);
    window_collisions_ = stats_.collisions;
    window_crossings_ = stats_.cell_crossings;
    next_adapt_ = stats_.collisions + particles_.size() / 2;
    if (collisions <= 0) return;
    const double per_collision = crossings / collisions;
    double width = box_.min_width;
    if (per_collision > 3.0 && width < widest_cell_width_ * (1.0 - 1e-9))
        width = std::min(1.5 * width, widest_cell_width_);
    else if (per_collision < 0.5 && width > base_cell_width_ * (1.0 + 1e-9))
        width = std::max(base_cell_width_, width / 1.5);
    else
        return;
    box_ = PeriodicBox<D>(box_.L, width);
    rebuild();
    ++stats_.cell_resizes;
}

// New scaled clock t' = (t - now)/s with velocities v' = s v: every trajectory is unchanged in
// real space and the order of all pending events is preserved.
template <int D>
void Engine<D>::rebase_clock(double s) {
    const double t0 = now_;
    time_offset_ += velocity_scale_ * static_cast<long double>(now_);
    auto shift = [t0, s](double t) { return t == kInf ? kInf : (t - t0) / s; };
    for (Particle& p : particles_) {
        p.t = shift(p.t);
        p.coll_time = shift(p.coll_time);
        for (int k = 0; k < D; ++k) p.v[k] *= s;
    }
    for (double& t : last_collision_) t = t == -kInf ? -kInf : (t - t0) / s;
    now_ = 0.0;
    velocity_scale_ *= s;
    ln_velocity_scale_ += std::log(s);
    kinetic_energy_scaled_ *= s * s;
    // Each event's time is the earlier of its collision and its crossing; shifting the earlier
    // gives the same bits as taking the earlier of the shifted two (the shift is monotone).
    calendar_.assign(particles_.size(), [this, &shift](std::size_t i) {
        return shift(calendar_.time_of(static_cast<std::int32_t>(i)));
    });
}

// Before each rescaling the centre-of-mass velocity is set back to zero. It is zero in exact
// arithmetic, but round-off leaves a drift of about 1e-16 of the thermal speed at the time it
// was made, and inelastic collisions never damp it: after E/E0 ~ e^-75 that frozen drift
// outweighs the thermal motion and the gas would stream instead of cool. A uniform boost
// leaves every relative motion, hence every predicted collision, unchanged; only the cell
// crossings are predicted anew.
template <int D>
void Engine<D>::rescale_velocities() {
    Vec<D> mean{};
    for (Particle& p : particles_) {
        advance(p);
        for (int k = 0; k < D; ++k) mean[k] += p.v[k];
    }
    for (int k = 0; k < D; ++k) mean[k] /= static_cast<double>(particles_.size());
    // Walls exchange momentum: there the centre-of-mass velocity is physics, not drift.
    bool any_wall = false;
    for (int k = 0; k < D; ++k) any_wall = any_wall || walls_[static_cast<std::size_t>(k)];
    if (!any_wall)
        for (Particle& p : particles_)
            for (int k = 0; k < D; ++k) p.v[k] -= mean[k];
    // The boost moves every crossing: each event becomes the earlier of the new crossing and
    // the (unchanged) collision, and rebase_clock then shifts and refiles them all.
    calendar_.assign(particles_.size(), [this](std::size_t i) {
        const auto k = static_cast<std::int32_t>(i);
        return std::min(particles_[i].coll_time,
                        predict_crossing(k, box_.coords_of_cell(particles_[i].cell)).time);
    });
    refresh_energy();
    const double s = std::sqrt(energy_at_rescale_ / kinetic_energy_scaled_);
    rebase_clock(s);
    ++stats_.rescalings;
}

template <int D>
void Engine<D>::rebuild() {
    const std::size_t n = particles_.size();
    rebase_clock(1.0); // keeps the scaled clock small, so positions keep full precision
    for (Particle& p : particles_) advance(p);
    // Sort the storage along a Z-order (Morton) curve through the cells: neighbours in space
    // become neighbours in memory in every direction, not only along x.
    auto spread = [](std::uint64_t v) { // bits of v to every D-th bit
        std::uint64_t r = 0;
        for (int b = 0; b < 21; ++b) r |= ((v >> b) & 1u) << (D * b);
        return r;
    };
    HugeVector<std::pair<std::uint64_t, std::int32_t>> keys(n);
    for (std::size_t i = 0; i < n; ++i) {
        for (int k = 0; k < D; ++k) particles_[i].r[k] = box_.wrap(particles_[i].r[k], k);
        const auto c = box_.coords_of_cell(box_.cell_of_position(particles_[i].r));
        std::uint64_t key = 0;
        for (int k = 0; k < D; ++k) key |= spread(static_cast<std::uint64_t>(c[k])) << k;
        keys[i] = {key, static_cast<std::int32_t>(i)};
    }
    std::sort(keys.begin(), keys.end()); // ties by index: deterministic
    std::vector<std::int32_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = keys[i].second;
    const std::int64_t ncell = box_.cell_count();
    HugeVector<Particle> sorted(n);
    std::vector<std::int32_t> sorted_id(n);
    std::vector<double> sorted_last(last_collision_.size());
    for (std::size_t k = 0; k < n; ++k) {
        sorted[k] = particles_[order[k]];
        sorted_id[k] = id_[order[k]];
        if (!last_collision_.empty()) sorted_last[k] = last_collision_[order[k]];
    }
    particles_.swap(sorted);
    id_.swap(sorted_id);
    last_collision_.swap(sorted_last);

    cells_.reset(static_cast<std::size_t>(ncell),
                 CellList::capacity_for(
                     *std::max_element(box_.cell_width.begin(), box_.cell_width.end()), D));
    candidates_.assign(static_cast<std::size_t>(cells_.stride()) * (D == 2 ? 10 : 28), -1);
    candidate_times_.assign(candidates_.size(), kInf);
    for (std::size_t i = 0; i < n; ++i) {
        particles_[i].cell = box_.cell_of_position(particles_[i].r);
        cells_.insert(particles_[i].cell, static_cast<std::int32_t>(i));
    }
    // Predict from scratch. Predictions not yet made count as "never", so no pair is skipped
    // on the strength of a stale time (see earliest_collision).
    for (Particle& p : particles_) {
        p.coll_time = kInf;
        p.coll_partner = -1;
    }
    for (std::size_t i = 0; i < n; ++i) predict_all_neighbours(static_cast<std::int32_t>(i));
    ++stats_.resorts;
}

template <int D>
void Engine<D>::refresh_energy() {
    double e = 0.0;
    for (const Particle& p : particles_) e += 0.5 * dot<D>(p.v, p.v);
    kinetic_energy_scaled_ = e;
}

template <int D>
double Engine<D>::ln_energy_ratio() const {
    return std::log(kinetic_energy_scaled_) - 2.0 * ln_velocity_scale_ - ln_initial_energy_;
}

template <int D>
double Engine<D>::energy_ratio() const {
    return std::exp(ln_energy_ratio());
}

template <int D>
long double Engine<D>::kinetic_energy() const {
    return static_cast<long double>(kinetic_energy_scaled_) / (velocity_scale_ * velocity_scale_) /
           static_cast<long double>(particles_.size());
}

template <int D>
std::vector<Vec<D>> Engine<D>::positions() const {
    std::vector<Vec<D>> out(particles_.size());
    for (std::size_t i = 0; i < particles_.size(); ++i) {
        const Particle& p = particles_[i];
        Vec<D>& r = out[static_cast<std::size_t>(id_[i])];
        for (int k = 0; k < D; ++k) r[k] = box_.wrap(p.r[k] + p.v[k] * (now_ - p.t), k);
    }
    return out;
}

template <int D>
std::vector<Vec<D>> Engine<D>::velocities() const {
    std::vector<Vec<D>> out(particles_.size());
    for (std::size_t i = 0; i < particles_.size(); ++i)
        for (int k = 0; k < D; ++k)
            out[static_cast<std::size_t>(id_[i])][k] =
                static_cast<double>(particles_[i].v[k] / velocity_scale_);
    return out;
}

template <int D>
Vec<D> Engine<D>::total_momentum() const {
    Vec<D> g{};
    for (const Particle& p : particles_)
        for (int k = 0; k < D; ++k) g[k] += p.v[k];
    for (int k = 0; k < D; ++k) g[k] = static_cast<double>(g[k] / velocity_scale_);
    return g;
}

template <int D>
void Engine<D>::velocity_moments(double& v2, double& v4) const {
    const double n = static_cast<double>(particles_.size());
    Vec<D> mean{};
    for (const Particle& p : particles_)
        for (int k = 0; k < D; ++k) mean[k] += p.v[k] / n;
    double s2 = 0.0, s4 = 0.0;
    for (const Particle& p : particles_) {
        double c2 = 0.0;
        for (int k = 0; k < D; ++k) c2 += (p.v[k] - mean[k]) * (p.v[k] - mean[k]);
        s2 += c2;
        s4 += c2 * c2;
    }
    const double scale2 = static_cast<double>(1.0L / (velocity_scale_ * velocity_scale_));
    v2 = s2 / n * scale2;
    v4 = s4 / n * scale2 * scale2;
}

template <int D>
std::size_t Engine<D>::count_overlaps(double tolerance) const {
    const double limit = (1.0 - tolerance) * (1.0 - tolerance);
    std::vector<Vec<D>> r(particles_.size());
    for (std::size_t i = 0; i < particles_.size(); ++i)
        for (int k = 0; k < D; ++k)
            r[i][k] = particles_[i].r[k] + particles_[i].v[k] * (now_ - particles_[i].t);
    std::size_t overlaps = 0;
    for (std::size_t i = 0; i < particles_.size(); ++i) {
        const auto home = box_.coords_of_cell(particles_[i].cell);
        const int span = 3;
        const int cells = D == 2 ? span * span : span * span * span;
        for (int o = 0; o < cells; ++o) {
            std::array<int, D> c{};
            int rem = o;
            for (int k = 0; k < D; ++k) {
                c[k] = (home[k] + rem % span - 1 + box_.cells[k]) % box_.cells[k];
                rem /= span;
            }
            const std::int32_t cell = box_.cell_of_coords(c);
            for (int s = 0; s < cells_.count(cell); ++s) {
                const std::int32_t j = cells_.slots(cell)[s];
                if (static_cast<std::size_t>(j) <= i) continue;
                const Vec<D> d = box_.separation(r[i], r[static_cast<std::size_t>(j)]);
                if (dot<D>(d, d) < limit) ++overlaps;
            }
        }
    }
    return overlaps;
}

template <int D>
std::size_t Engine<D>::memory_bytes() const {
    return particles_.capacity() * sizeof(Particle) + crossing_axis_.capacity() +
           last_collision_.capacity() * sizeof(double) +
           (id_.capacity() + candidates_.capacity()) * sizeof(std::int32_t) +
           cells_.memory_bytes() + calendar_.memory_bytes();
}

template class Engine<2>;
template class Engine<3>;

} // namespace granflow::particle
