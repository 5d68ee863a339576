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

} // namespace granflow
