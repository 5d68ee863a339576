#pragma once
// Event-driven molecular dynamics of smooth inelastic hard disks (D = 2) or spheres (D = 3)
// in a periodic box. Units sigma = m = 1.
//
// Algorithm (one pending event per particle, Isobe-style):
//  - each particle keeps its position at its own time t (lazy update) and a collision counter;
//  - its next event is the earlier of its best predicted collision and its next cell crossing;
//    the calendar (event_calendar.hpp) orders particles by that time;
//  - a collision prediction stores the partner's counter; when the partner has collided since,
//    the event is stale and the particle simply re-predicts (no event deletion anywhere);
//  - a candidate partner j is ignored when the pair's collision lies after j's own predicted
//    collision, because j will rescan its whole neighbourhood by then (fewer stale events);
//  - after a cell crossing only the newly adjacent slab of cells is scanned;
//  - a pair found in contact or overlapping (round-off) and approaching collides at once, so
//    particles never pass through each other;
//  - velocities are rescaled by s whenever the kinetic energy fell by a set factor, and the clock
//    is rebased, so that neither velocities nor times underflow in a cooling gas; the product of
//    the scales is tracked so the real t and E are exact.

#include "cell_list.hpp"
#include "event_calendar.hpp"
#include "huge_pages.hpp"
#include "periodic_box.hpp"
#include "vec.hpp"

#include "granflow/random.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace granflow::particle {

struct EngineOptions {
    double alpha = 1.0;       // restitution coefficient
    double tc = 0.0;          // TC model duration in real time (0: off)
    bool tc_relative = false; // tc in units of the current mean free time instead
                              // (stays effective however far the gas has cooled)
    // Walls at 0 and L across axis k where walls[k] (all axes: a closed box; axis 0 only: a
    // channel, periodic along the others): centres confined to [0.5, L - 0.5] in an engine box
    // one sigma longer across the walls, whose last sigma is an empty gap no pair can reach
    // across. Wall hits are events beside collisions and crossings.
    std::array<bool, 3> walls{};
    // Thermal walls: a particle hitting wall w (2k at 0, 2k + 1 at L on axis k) leaves it with
    // a velocity from the Maxwell flux at wall_temperature[w] (units of T0); 0 makes that wall
    // specular.
    std::array<double, 6> wall_temperature{};
    std::uint64_t wall_seed = 1;
    double rescale_factor = 16.0; // rescale velocities when E fell by this factor
    double cell_width = 0.0;      // 0: automatic (see engine.cpp)
    double sort_interval = 0.0;   // spatial re-sort every this many collisions per particle
                                  // (0: automatic, negative: never)
};

struct EngineStatistics {
    std::uint64_t collisions = 0;         // since the last reset_clock()
    std::uint64_t tc_collisions = 0;      // collisions the TC model made elastic
    std::uint64_t contact_collisions = 0; // pairs found overlapping by round-off and resolved
    std::uint64_t cell_crossings = 0;
    std::uint64_t stale_events = 0;
    std::uint64_t rescalings = 0;
    std::uint64_t resorts = 0;
    std::uint64_t cell_resizes = 0; // automatic cell-width changes
    std::uint64_t wall_hits = 0;    // reflections or re-emissions at the walls (closed box)
    double wall_heat = 0.0;         // energy the thermal walls gave the gas (units of T0)
    // Per wall (index 2k for the wall at 0 on axis k, 2k + 1 for the one at L), cumulative,
    // real units (m = 1): the energy each gave the gas, and the normal momentum each gave it.
    std::array<double, 6> wall_energy{}, wall_impulse{};
};

template <int D>
class Engine {
  public:
    // Positions must be non-overlapping; velocities in units of sqrt(T(0)/m).
    Engine(double L, const std::vector<Vec<D>>& positions, const std::vector<Vec<D>>& velocities,
           const EngineOptions& options);

    // Processes events until collisions() == target. Returns false if the calendar ran dry (all
    // particles at rest), true otherwise.
    bool run_until_collisions(std::uint64_t target);

    // t = 0, C = 0, E(0) = current energy, statistics cleared (end of equilibration).
    void reset_clock();
    void set_alpha(double alpha) { alpha_ = alpha; }
    double alpha() const { return alpha_; }

    std::size_t size() const { return particles_.size(); }
    double box_side(int k = 0) const { return box_.L[static_cast<std::size_t>(k)]; }
    double cell_width() const { return box_.cell_width[0]; }
    const EngineStatistics& statistics() const { return stats_; }
    std::uint64_t collisions() const { return stats_.collisions; }

    // Real time since reset_clock().
    long double time() const { return time_offset_ + velocity_scale_ * now_; }
    // ln(E/E(0)) and E/E(0) (the latter underflows to 0 long before the former does).
    double ln_energy_ratio() const;
    double energy_ratio() const;
    // Kinetic energy per particle in real units, from the running sum.
    long double kinetic_energy() const;

    // Real-unit state, in the order particles were given (particle id order). Positions are
    // wrapped into [0, L)^D and taken at the current time.
    std::vector<Vec<D>> positions() const;
    std::vector<Vec<D>> velocities() const;
    Vec<D> total_momentum() const;
    // Recomputes the kinetic energy from the velocities (removes the running sum's round-off).
    void refresh_energy();
    // Moments <v^2>, <v^4> of the peculiar velocity, in real units.
    void velocity_moments(double& v2, double& v4) const;

    // Sum over collisions of r_ij . Delta p_i (real units) since reset_clock() or
    // reset_virial(): the collisional part of the pressure, p* = 1 + W/(d N T t).
    double virial() const { return virial_; }
    void reset_virial() { virial_ = 0.0; }

    // Pairs closer than (1 - tolerance) sigma, by a full cell-list search.
    std::size_t count_overlaps(double tolerance = 1e-9) const;

    // Bytes held by the engine's arrays.
    std::size_t memory_bytes() const;

    // Brings every particle to the current time, re-sorts the storage by cell and re-predicts
    // every event (done automatically every sort_interval collisions per particle).
    void rebuild();

  private:
    // What a prediction reads of a candidate (r, v, t, coll_time) comes first, in one run of
    // 2D + 2 <= 8 doubles: earliest_collision loads it as one vector per candidate.
    struct alignas(D == 2 ? 64 : 16) Particle {
        Vec<D> r;                 // position at time t
        Vec<D> v;                 // velocity (scaled units)
        double t;                 // the particle's own clock (scaled units)
        double coll_time;         // best predicted collision
        std::uint32_t collisions; // counter that invalidates predictions involving it
        std::int32_t cell;
        std::int32_t coll_partner;
        std::uint32_t coll_partner_collisions;
    };
    struct Crossing {
        double time;
        std::int32_t dim;
        std::int32_t dir;
    };

    void advance(Particle& p) const;
    Crossing crossing_of(std::int32_t i, double time) const;
    int gather(const std::array<int, D>& home, const std::array<int, D>& lo,
               const std::array<int, D>& hi);
    void earliest_collision(std::int32_t i, int candidates, double& best_time,
                            std::int32_t& best_partner);
    void predict(std::int32_t i, const std::array<int, D>& home, const std::array<int, D>& lo,
                 const std::array<int, D>& hi, bool keep_current);
    void predict_all_neighbours(std::int32_t i);
    Crossing predict_crossing(std::int32_t i, const std::array<int, D>& home);
    void collide(std::int32_t i, std::int32_t j);
    void cross(std::int32_t i, const Crossing& x);
    bool search_block(std::int32_t i, double time, std::array<int, D>& lo,
                      std::array<int, D>& hi) const;
    void prefetch_ahead();
    void prefetch_search(const EventCalendar::Entry& e) const;
    void prefetch_candidates(const EventCalendar::Entry& e);
    void prefetch_cells(const std::array<int, D>& home, const std::array<int, D>& lo,
                        const std::array<int, D>& hi) const;
    void rescale_velocities();
    void adapt_cell_width();
    void rebase_clock(double s);

    PeriodicBox<D> box_;
    double alpha_;
    double tc_real_;
    bool tc_relative_ = false;
    std::array<bool, 3> walls_{};
    std::array<double, 6> wall_temperature_{};
    Random wall_rng_{1};
    void wall(std::int32_t i, const Crossing& x); // reflection at the wall of its next event
    double omega_unit_ = 0.0; // Enskog collision frequency at T = 1 (mean free time = 1/omega)
    double rescale_factor_;
    double sort_interval_;
    bool prefetch_ = true; // see the constructor

    HugeVector<Particle> particles_;
    // The axis and direction of each particle's next crossing, dim * 8 + dir + 2 (dir = +-1
    // a cell boundary, +-2 a wall); its time is the calendar's whenever it comes before the
    // collision. One byte instead of a 16-byte record: a line fewer per event at large N.
    std::vector<std::uint8_t> crossing_axis_;
    std::vector<double> last_collision_; // for the TC model (scaled clock); empty if tc = 0
    std::vector<std::int32_t> id_;       // storage index -> particle id
    CellList cells_;
    std::vector<std::int32_t> candidates_; // scratch for gather()
    std::vector<double> candidate_times_;  // scratch for earliest_collision()
    EventCalendar calendar_;

    double now_ = 0.0;                  // scaled clock
    long double time_offset_ = 0.0L;    // real time at scaled clock 0
    long double velocity_scale_ = 1.0L; // S: v_scaled = S v_real, dt_real = S dt_scaled
    double ln_velocity_scale_ = 0.0;
    double kinetic_energy_scaled_ = 0.0; // sum of v^2/2 in scaled units
    double energy_at_rescale_ = 0.0;
    double ln_initial_energy_ = 0.0; // ln E(0), real units
    double virial_ = 0.0;
    std::uint64_t next_sort_ = 0;
    bool adaptive_cells_ = false;
    double base_cell_width_ = 1.0, widest_cell_width_ = 1.0;
    std::uint64_t next_adapt_ = 0, window_collisions_ = 0, window_crossings_ = 0;
    EngineStatistics stats_;
};

} // namespace granflow::particle
