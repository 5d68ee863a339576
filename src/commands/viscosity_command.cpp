// granflow viscosity: how the particles' shear viscosity compares with Enskog's, per area
// fraction, from the decay of transverse velocity modes (particle/shear_mode.hpp). This is the
// measurement behind physics::measured_viscosity_factor (continuum.dense_viscosity).

#include "viscosity_command.hpp"

#include "shear_mode.hpp"

#include "granflow/physics/gas_model.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/scene.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>

namespace granflow {

int run_viscosity(const ViscosityOptions& o) {
    if (o.phis.empty()) throw InputError("--phi: give at least one area fraction");
    for (double phi : o.phis)
        if (!(phi >= 0.01 && phi <= 0.72))
            throw InputError("--phi " + std::to_string(phi) +
                             ": must lie in [0.01, 0.72] (a liquid: above it the disks order)");
    if (!(o.runs >= 2 && o.runs <= 10000))
        throw InputError("--runs " + std::to_string(o.runs) + ": must lie in [2, 10000]");
    if (!(o.n >= 400 && o.n <= 10000000))
        throw InputError("--n " + std::to_string(o.n) + ": must lie in [400, 1e7]");
    if (!(o.amplitude > 0 && o.amplitude <= 1))
        throw InputError("--amplitude " + std::to_string(o.amplitude) +
                         ": must lie in (0, 1] sqrt(T/m)");
    if (!(o.melt >= 0 && o.melt <= 1e5))
        throw InputError("--melt " + std::to_string(o.melt) + ": must lie in [0, 1e5]");
    auto rows = nlohmann::json::array();
    const bool table = !o.json && !o.quiet;
    if (table)
        std::printf("%6s %6s %10s %10s %16s %10s %8s\n", "phi", "runs", "nu", "nu_Enskog",
                    "eta/eta_Enskog", "measured", "k sigma");
    for (double phi : o.phis) {
        particle::ShearModeOptions so;
        so.n = static_cast<std::size_t>(o.n);
        so.phi = phi;
        so.seed = o.seed;
        so.amplitude = o.amplitude;
        so.melt = o.melt;
        particle::ShearModeEnsemble e;
        try {
            e = particle::measure_shear_mode_ensemble(so, o.runs);
        } catch (const std::invalid_argument& x) {
            throw InputError("--phi " + std::to_string(phi) + ": " + x.what());
        }
        const double factor = physics::measured_viscosity_factor(phi);
        if (o.json)
            rows.push_back({{"phi", phi},
                            {"runs", o.runs},
                            {"nu", e.nu},
                            {"nu_enskog", e.nu_enskog},
                            {"ratio", e.ratio},
                            {"ratio_standard_error", e.ratio_standard_error},
                            {"measured_factor", factor},
                            {"k_sigma", e.k}});
        else if (table)
            std::printf("%6.3f %6d %10.4g %10.4g %8.3f +- %5.3f %10.3f %8.4f\n", phi, o.runs, e.nu,
                        e.nu_enskog, e.ratio, e.ratio_standard_error, factor, e.k);
    }
    if (o.json && !o.quiet)
        std::cout << nlohmann::json{{"n", o.n}, {"amplitude", o.amplitude}, {"points", rows}}.dump(
                         2)
                  << "\n";
    return 0;
}

} // namespace granflow
