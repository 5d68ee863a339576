#include "granflow/system_config.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include <cmath>

namespace granflow {

SystemConfig read_system(const Scene& scene, bool need_particle_count) {
    SystemConfig s;
    const auto d = scene.get_int("system.dimension");
    if (d != 2 && d != 3) scene.fail("system.dimension", "must be 2 or 3");
    s.dimension = static_cast<int>(d);

    const bool has_N = scene.has("system.N");
    if (need_particle_count || has_N) {
        s.N = scene.get_int("system.N");
        if (s.N < 2) scene.fail("system.N", "need at least 2 particles");
        if (s.N > 2'000'000'000) scene.fail("system.N", "more particles than the engine indexes");
    }
    const double vd = physics::particle_volume(s.dimension);
    const std::string size_key = has_N || need_particle_count
                                     ? scene.require_one_of("system.L", "system.phi")
                                     : std::string("both");
    if (size_key == "both") {
        s.L = scene.get_double("system.L");
        s.phi = scene.get_double("system.phi");
        if (!(s.L > 0)) scene.fail("system.L", "box side must be positive");
        if (!(s.phi > 0 && s.phi < 1))
            scene.fail("system.phi", "volume fraction must lie in (0, 1)");
        s.n = s.phi / vd;
    } else if (size_key == "system.L") {
        s.L = scene.get_double("system.L");
        if (!(s.L > 0)) scene.fail("system.L", "box side must be positive");
        s.n = static_cast<double>(s.N) / std::pow(s.L, s.dimension);
        s.phi = s.n * vd;
        if (!(s.phi < 1))
            scene.fail("system.L", "box too small: volume fraction " + std::to_string(s.phi));
    } else {
        s.phi = scene.get_double("system.phi");
        if (!(s.phi > 0 && s.phi < 1))
            scene.fail("system.phi", "volume fraction must lie in (0, 1)");
        s.n = s.phi / vd;
        s.L = std::pow(static_cast<double>(s.N) / s.n, 1.0 / s.dimension);
    }

    // A box no particle simulation or grid could hold (and inf, nan): refused here, before any
    // size derived from it overflows.
    if (!(s.L <= 1e7))
        scene.fail(size_key == "system.phi" ? "system.phi" : "system.L",
                   "box side " + std::to_string(s.L) + " sigma: at most 1e7");
    const std::string r = scene.require_one_of("system.alpha", "system.epsilon");
    if (r == "system.alpha") {
        s.alpha = scene.get_double("system.alpha");
        if (!(s.alpha > 0 && s.alpha <= 1))
            scene.fail("system.alpha", "restitution must lie in (0, 1]");
    } else {
        const double eps = scene.get_double("system.epsilon");
        if (!(eps >= 0 && eps < 1))
            scene.fail("system.epsilon", "epsilon = 1 - alpha must lie in [0, 1)");
        s.alpha = 1.0 - eps;
    }
    const auto seed = scene.get_int("system.seed", 1);
    if (seed < 0) scene.fail("system.seed", "must be non-negative");
    s.seed = static_cast<std::uint64_t>(seed);
    return s;
}

double read_tau_end(const Scene& scene) {
    const double tau_end = scene.get_double("run.tau_end");
    // 1e9 collisions per particle is far beyond any run (the longest measured are 1e4).
    if (!(tau_end > 0 && tau_end <= 1e9))
        scene.fail("run.tau_end", "must lie in (0, 1e9] (collisions per particle)");
    return tau_end;
}

void check_series_spacing(const Scene& scene, double tau_end, double series_dtau) {
    if (!(series_dtau > 0)) scene.fail("observables.series_dtau", "must be positive");
    if (tau_end / series_dtau > kMaxSeriesPoints)
        scene.fail("observables.series_dtau", "gives " + std::to_string(tau_end / series_dtau) +
                                                  " series points to tau_end (at most " +
                                                  std::to_string(kMaxSeriesPoints) + ")");
}

WallConfig read_walls(const Scene& scene, int dimension) {
    WallConfig w;
    if (scene.has("particles.boundary") || scene.has("particles.wall_temperature"))
        scene.fail(scene.has("particles.boundary") ? "particles.boundary"
                                                   : "particles.wall_temperature",
                   "moved to [boundary] (kind, wall_temperature), shared with the continuum");
    w.kind = scene.get_string("boundary.kind", "periodic");
    if (w.kind == "channel") {
        w.axes[0] = true;
    } else if (w.kind == "box") {
        for (int k = 0; k < dimension; ++k) w.axes[static_cast<std::size_t>(k)] = true;
    } else if (w.kind != "periodic") {
        scene.fail("boundary.kind", "must be \"periodic\", \"channel\" (walls at x = 0 and x = L, "
                                    "periodic along the other axes) or \"box\" (walls on every "
                                    "axis)");
    }
    const int walls = w.kind == "channel" ? 2 : (w.kind == "box" ? 2 * dimension : 0);
    if (walls == 0) {
        if (scene.has("boundary.wall_temperature"))
            scene.fail("boundary.wall_temperature", "a periodic box has no walls");
        for (const char* key : {"boundary.slip", "boundary.temperature_jump"})
            if (scene.has(key)) scene.fail(key, "a periodic box has no walls");
        return w;
    }
    std::vector<double> tw{0.0};
    if (scene.has("boundary.wall_temperature")) {
        tw = scene.get_numbers("boundary.wall_temperature", {0.0});
    }
    if (tw.size() == 1) tw.assign(static_cast<std::size_t>(walls), tw[0]);
    if (tw.size() != static_cast<std::size_t>(walls))
        scene.fail("boundary.wall_temperature", "needs one temperature or one per wall (" +
                                                    std::to_string(walls) + " for a " + w.kind +
                                                    ")");
    for (std::size_t i = 0; i < tw.size(); ++i) {
        if (!(tw[i] >= 0 && tw[i] < 1e100))
            scene.fail("boundary.wall_temperature",
                       "must be >= 0 (0: a specular wall), got " + std::to_string(tw[i]));
        w.temperature[i] = tw[i];
    }
    w.slip = scene.get_bool("boundary.slip", false);
    w.temperature_jump = scene.get_bool("boundary.temperature_jump", false);
    return w;
}

} // namespace granflow
