#include "granflow/continuum/config.hpp"

#include "granflow/analysis/field_file.hpp"
#include "granflow/continuum/local_terms.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

namespace granflow::continuum {

std::string to_string(HandoverFilter filter) {
    switch (filter) {
    case HandoverFilter::gaussian:
        return "gaussian";
    case HandoverFilter::wiener:
        return "wiener";
    case HandoverFilter::subtraction:
        return "subtraction";
    }
    return "?";
}

std::string to_string(InitialKind kind) {
    switch (kind) {
    case InitialKind::noise:
        return "noise";
    case InitialKind::mode:
        return "mode";
    case InitialKind::hcs:
        return "hcs";
    case InitialKind::file:
        return "file";
    case InitialKind::restart:
        return "restart";
    case InitialKind::continuum:
        return "continuum";
    case InitialKind::rest:
        return "rest";
    }
    return "?";
}

std::size_t field_index(FieldName field, int d) {
    switch (field) {
    case FieldName::n:
        return 0;
    case FieldName::ux:
        return 1;
    case FieldName::uy:
        return 2;
    case FieldName::uz:
        return 3;
    case FieldName::T:
        return static_cast<std::size_t>(d + 1);
    }
    return 0;
}

namespace {

// A scene word among the allowed ones, as its enum; the message lists them.
template <class Enum, std::size_t N>
Enum read_choice(const Scene& scene, const std::string& key, const std::string& fallback,
                 const std::pair<Enum, const char*> (&choices)[N], const std::string& message) {
    const std::string word = scene.get_string(key, fallback);
    for (const auto& [value, name] : choices)
        if (word == name) return value;
    scene.fail(key, message);
}

// continuum.transport and continuum.contact_value for the system's d and alpha.
physics::GasModel read_gas_model(const Scene& scene, const SystemConfig& system) {
    physics::GasModel m;
    m.d = system.dimension;
    m.alpha = system.alpha;
    try {
        m.model = physics::parse_transport_model(
            scene.get_string("continuum.transport", "elastic_enskog"));
    } catch (const std::invalid_argument& e) {
        scene.fail("continuum.transport", e.what());
    }
    try {
        m.close_packing =
            physics::parse_contact_value(scene.get_string("continuum.contact_value", "henderson"));
    } catch (const std::invalid_argument& e) {
        scene.fail("continuum.contact_value", e.what());
    }
    // The particles' measured factor where it was measured (2D), Enskog's elsewhere.
    try {
        m.measured_viscosity = physics::parse_dense_viscosity(
            scene.get_string("continuum.dense_viscosity", physics::dense_viscosity_name(m.d == 2)));
    } catch (const std::invalid_argument& e) {
        scene.fail("continuum.dense_viscosity", e.what());
    }
    if (m.measured_viscosity && m.d != 2)
        scene.fail("continuum.dense_viscosity",
                   "\"measured\" is measured for hard disks (system.dimension = 2) only");
    return m;
}

// The switches of the equations, into HydroOptions or WallHydroOptions (the same members).
template <class Options>
void read_switches(const Scene& scene, Options& h) {
    // Fluctuating runs have no filter by default: filtering the tendencies takes the flow
    // energy of the top modes out of the viscous damping but not out of the viscous heating,
    // which at the grid-scale roughness of noise heats the gas (docs/physics.md section 4).
    bool fluctuating = false;
    if constexpr (requires { h.fluctuating; }) fluctuating = h.fluctuating;
    h.filter_order = scene.get_double("continuum.filter_order", fluctuating ? 0.0 : 36.0);
    if (!(h.filter_order >= 0 && h.filter_order <= 100))
        scene.fail("continuum.filter_order", "must lie in [0, 100] (0: no filter)");
    h.tc = scene.get_double("continuum.tc", 0.0);
    if (!(h.tc >= 0 && h.tc <= 1e3))
        scene.fail("continuum.tc", "TC duration must lie in [0, 1e3] mean free times (0: off)");
    h.mu_term = scene.get_bool("continuum.mu_term", true);
    h.viscous_heating = scene.get_bool("continuum.viscous_heating", true);
    h.cooling = scene.get_bool("continuum.cooling", true);
    h.energy_equation = scene.get_bool("continuum.energy_equation", true);
}

// continuum.integrator (as given, or `fallback`); a method that does not exist is named.
Method read_method(const Scene& scene, const std::string& fallback) {
    try {
        return parse_method(scene.get_string("continuum.integrator", fallback));
    } catch (const std::invalid_argument& e) {
        scene.fail("continuum.integrator", e.what());
    }
}

// continuum.rtol, continuum.atol; a step below 1e-12 is a failure (a collapsing step size).
void read_tolerances(const Scene& scene, IntegratorConfig& in) {
    in.rtol = scene.get_double("continuum.rtol", 1e-6);
    in.atol = scene.get_double("continuum.atol", 1e-9);
    // Below 1e-13 no step meets the tolerance in double precision; 1 or more controls nothing.
    if (!(in.rtol >= 1e-13 && in.rtol < 1)) scene.fail("continuum.rtol", "must lie in [1e-13, 1)");
    if (!(in.atol >= 1e-300 && in.atol < 1)) scene.fail("continuum.atol", "must lie in (0, 1)");
    in.min_step = 1e-12;
}

// run.tau_end, the [observables] schedule and continuum.max_energy_error.
void read_schedule(const Scene& scene, RunSettings& c) {
    c.tau_end = read_tau_end(scene);
    auto taus = scene.get_doubles("observables.fields_tau", {});
    for (double t : taus)
        if (!(t >= 0 && t <= c.tau_end))
            scene.fail("observables.fields_tau", "every tau must lie in [0, run.tau_end]");
    std::sort(taus.begin(), taus.end());
    c.fields_tau = taus;
    c.series_dtau = scene.get_double("observables.series_dtau", std::max(c.tau_end / 200.0, 1e-3));
    c.max_energy_error = scene.get_double("continuum.max_energy_error", 0.1);
    if (!(c.max_energy_error > 0))
        scene.fail("continuum.max_energy_error", "must be positive (a relative energy error)");
    check_series_spacing(scene, c.tau_end, c.series_dtau);
    c.scene = {scene.text(), scene.effective_text()};
}

constexpr std::pair<FieldName, const char*> kFields[] = {{FieldName::n, "n"},
                                                         {FieldName::T, "T"},
                                                         {FieldName::ux, "ux"},
                                                         {FieldName::uy, "uy"},
                                                         {FieldName::uz, "uz"}};

[[noreturn]] void fail_file(const std::string& key, const std::string& path,
                            const std::string& what) {
    throw InputError(key + " (" + path + "): " + what);
}

} // namespace

HandoverFilter read_handover_filter(const Scene& scene, const std::string& key,
                                    HandoverFilter fallback) {
    static constexpr std::pair<HandoverFilter, const char*> filters[] = {
        {HandoverFilter::gaussian, "gaussian"},
        {HandoverFilter::wiener, "wiener"},
        {HandoverFilter::subtraction, "subtraction"}};
    return read_choice(scene, key, to_string(fallback), filters,
                       "must be \"gaussian\", \"wiener\" or \"subtraction\"");
}

bool has_walls(const Scene& scene) {
    return scene.get_string("boundary.kind", "periodic") != "periodic";
}

ContinuumConfig read_continuum_config(const Scene& scene) {
    ContinuumConfig c;
    c.system = read_system(scene, false);
    read_schedule(scene, c);
    auto& h = c.hydro;
    // alpha = 1 is allowed: the HCS units are then fixed (T_H = T(0)), the elastic limit.
    h.model = read_gas_model(scene, c.system);
    h.phi0 = c.system.phi;
    h.L = c.system.L;
    // A number, or "auto" (the default): the cell size from the linear theory (auto_grid).
    c.grid_auto = !scene.has("continuum.grid") || scene.is_string("continuum.grid");
    if (c.grid_auto) {
        if (scene.get_string("continuum.grid", "auto") != "auto")
            scene.fail("continuum.grid", "a multiple of 4 in [8, 8192], or \"auto\"");
        c.grid_auto_cell = auto_cell_size(h.model, c.system.phi);
        h.grid = auto_grid(c.system.L, c.grid_auto_cell);
    } else {
        h.grid = static_cast<int>(scene.get_int("continuum.grid"));
    }
    if (h.grid < 8 || h.grid % 4 || h.grid > 8192)
        scene.fail("continuum.grid", "must be a multiple of 4 in [8, 8192]");
    // Hydrodynamics describes averages over many particles: cells far below sigma are not a
    // continuum (and L/grid is what the stiffness of the diffusion scales with).
    if (c.system.L / h.grid < 0.25)
        scene.fail("continuum.grid", "cells of " + std::to_string(c.system.L / h.grid) +
                                         " sigma: at least sigma/4 (L/4 points a side)");
    // Enskog's equation of state holds up to random close packing.
    if (!(c.system.phi < physics::torquato_close_packing(c.system.dimension)))
        scene.fail(scene.has("system.phi") ? "system.phi" : "system.N",
                   "volume fraction " + std::to_string(c.system.phi) +
                       " at or above random close packing (" +
                       std::to_string(physics::torquato_close_packing(c.system.dimension)) +
                       "): no fluid to describe");
    const std::string eqs = scene.get_string("continuum.equations", "nonlinear");
    if (eqs != "nonlinear" && eqs != "linearised")
        scene.fail("continuum.equations", "must be \"nonlinear\" or \"linearised\"");
    h.linearised = eqs == "linearised";
    h.fluctuating = scene.get_bool("continuum.fluctuating", false);
    read_switches(scene, h);
    // The cluster closure's defaults apply to deterministic nonlinear runs; elsewhere the
    // shock viscosity is off and refused: the linearised equations have no compressions to
    // capture, and in fluctuating runs it would damp the noise that fluctuation-dissipation
    // balance sets.
    const bool closure = !h.linearised && !h.fluctuating;
    h.shock_viscosity =
        scene.get_double("continuum.shock_viscosity", closure ? kDefaultShockViscosity : 0.0);
    if (!(h.shock_viscosity >= 0 && h.shock_viscosity <= 100))
        scene.fail("continuum.shock_viscosity", "must lie in [0, 100] (0: off)");
    if (!closure && h.shock_viscosity > 0)
        scene.fail("continuum.shock_viscosity",
                   "is for deterministic nonlinear runs (not linearised or fluctuating ones)");

    // The packed-phase pressure (local_terms.hpp) and its volume fractions.
    h.packing_pressure = scene.get_double("continuum.packing_pressure",
                                          h.linearised ? 0.0 : kDefaultPackingPressure);
    if (!(h.packing_pressure >= 0 && h.packing_pressure <= 1e6))
        scene.fail("continuum.packing_pressure", "must lie in [0, 1e6] (0: off)");
    {
        const int d = c.system.dimension;
        h.packing_onset =
            scene.get_double("continuum.packing_onset", physics::torquato_close_packing(d));
        h.packing_limit =
            scene.get_double("continuum.packing_limit", physics::crystalline_close_packing(d));
        if (!(h.packing_limit > 0 && h.packing_limit < 1))
            scene.fail("continuum.packing_limit", "must lie in (0, 1)");
        if (!(h.packing_onset > c.system.phi && h.packing_onset < h.packing_limit))
            scene.fail("continuum.packing_onset", "must lie between system.phi (" +
                                                      std::to_string(c.system.phi) +
                                                      ") and continuum.packing_limit (" +
                                                      std::to_string(h.packing_limit) + ")");
    }
    if (h.linearised && h.packing_pressure > 0)
        scene.fail("continuum.packing_pressure", "is for the nonlinear equations");
    // The Knudsen limit of the transport (local_terms.hpp), in grid cells.
    h.knudsen_limit =
        scene.get_double("continuum.knudsen_limit", closure ? kDefaultKnudsenLimit : 0.0);
    if (!(h.knudsen_limit == 0 || (h.knudsen_limit >= 0.5 && h.knudsen_limit <= 100)))
        scene.fail("continuum.knudsen_limit", "must be 0 (off) or lie in [0.5, 100] grid cells");
    if (!closure && h.knudsen_limit > 0)
        scene.fail("continuum.knudsen_limit",
                   "is for deterministic nonlinear runs (the linear theory and the random fluxes "
                   "use the unlimited coefficients)");
    // The spectral filter's energy in the balance (hydrodynamics.hpp, filter_energy): exact,
    // for 2(d + 2) more transforms per right-hand side (about a tenth of a 2D run's time).
    h.book_filter = scene.get_bool("continuum.book_filter", true);
    if (h.linearised && h.tc > 0)
        scene.fail("continuum.tc", "the TC model is for the nonlinear equations");
    h.threads = static_cast<int>(scene.get_int("continuum.threads", 1));
    if (h.threads < 1 || h.threads > 256) scene.fail("continuum.threads", "must lie in [1, 256]");
    h.fft_measure = scene.get_bool("continuum.fft_measure", false);
    auto& in = c.integrator;
    in.method = read_method(scene, h.fluctuating ? "srk3" : "imex4");
    if (h.fluctuating) {
        if (in.method != Method::srk3)
            scene.fail("continuum.integrator",
                       "fluctuating hydrodynamics is integrated by \"srk3\" (fixed steps)");
        if (h.linearised) scene.fail("continuum.fluctuating", "is for the nonlinear equations");
        const std::string form = scene.get_string("continuum.fluctuating_rhs", "energy");
        if (form != "energy" && form != "spectral")
            scene.fail("continuum.fluctuating_rhs", "must be \"energy\" or \"spectral\"");
        h.energy_keeping = form == "energy";
        try {
            h.granular_noise =
                physics::parse_noise(scene.get_string("continuum.noise", "landau_lifshitz"),
                                     c.system.dimension, c.system.alpha);
        } catch (const std::invalid_argument& e) {
            scene.fail("continuum.noise", e.what());
        }
    } else {
        for (const char* key : {"continuum.fluctuating_rhs", "continuum.noise"})
            if (scene.has(key)) scene.fail(key, "is for continuum.fluctuating = true");
    }
    if (!h.fluctuating && in.method == Method::srk3) {
        scene.fail("continuum.integrator", "\"srk3\" is for continuum.fluctuating = true");
    }
    // The ImEx split: "constant" (the mean state's diffusion implicit, solved directly) or
    // "variable" (the whole viscous stress and heat flux implicit, Newton-Krylov).
    const std::string split = scene.get_string("continuum.implicit", "constant");
    if (split != "constant" && split != "variable")
        scene.fail("continuum.implicit", "must be \"constant\" or \"variable\"");
    h.variable_implicit = split == "variable";
    in.newton_krylov = h.variable_implicit;
    if (h.variable_implicit && !is_imex(in.method))
        scene.fail("continuum.implicit", "\"variable\" is for the ImEx integrators (imex3, imex4, "
                                         "imex5)");
    if (h.variable_implicit && h.linearised)
        scene.fail("continuum.implicit", "\"variable\" is for the nonlinear equations");
    read_tolerances(scene, in);
    in.fixed_step = scene.get_double("continuum.fixed_step", 0.0);
    if (!(in.fixed_step >= 0 && in.fixed_step < 1e3))
        scene.fail("continuum.fixed_step", "must lie in [0, 1e3) (0: adaptive)");
    // tau_H runs at least as fast as tau/10 in any state that does not stop (docs/physics.md
    // section 6); more steps than this cannot finish.
    if (in.fixed_step > 0 && 10.0 * c.tau_end / in.fixed_step > 1e9)
        scene.fail("continuum.fixed_step", "needs more than 1e9 steps to run.tau_end");
    if (h.fluctuating && !(in.fixed_step > 0))
        scene.fail("continuum.fixed_step", "fluctuating runs need a fixed step (tau_H units)");
    auto& ic = c.initial;
    static constexpr std::pair<InitialKind, const char*> kinds[] = {
        {InitialKind::noise, "noise"},     {InitialKind::mode, "mode"},
        {InitialKind::hcs, "hcs"},         {InitialKind::file, "file"},
        {InitialKind::restart, "restart"}, {InitialKind::continuum, "continuum"}};
    ic.kind =
        read_choice(scene, "continuum.initial.kind", "noise", kinds,
                    "must be \"noise\", \"mode\", \"hcs\", \"file\", \"restart\" or \"continuum\"");
    const bool from_file = ic.kind == InitialKind::file || ic.kind == InitialKind::restart ||
                           ic.kind == InitialKind::continuum;
    if (from_file) {
        ic.path = scene.get_string("continuum.initial.path");
        ic.frame = scene.get_int("continuum.initial.frame", -1);
        if (ic.frame < -1)
            scene.fail("continuum.initial.frame", "must be a frame index >= 0 (or -1: the last)");
    }
    ic.amplitude =
        scene.get_double("continuum.initial.amplitude", ic.kind == InitialKind::mode ? 1e-3 : 1.0);
    if (!(ic.amplitude >= 0)) scene.fail("continuum.initial.amplitude", "must be >= 0");
    ic.smoothing = scene.get_double("continuum.initial.smoothing", 0.0);
    if (!(ic.smoothing >= 0))
        scene.fail("continuum.initial.smoothing", "must be >= 0 (a length in sigma)");
    ic.keep_unstable = scene.get_bool("continuum.initial.keep_unstable", false);
    if (ic.keep_unstable && ic.kind != InitialKind::noise && ic.kind != InitialKind::file &&
        ic.kind != InitialKind::continuum)
        scene.fail("continuum.initial.keep_unstable",
                   "applies to noise, file and continuum starts only");
    ic.filter = read_handover_filter(scene, "continuum.initial.filter");
    if (ic.filter != HandoverFilter::gaussian) {
        // The per-shell filters need the frame's sampling noise; the smoothing length and
        // keep_unstable are the Gaussian's.
        if (ic.kind != InitialKind::file && ic.kind != InitialKind::continuum)
            scene.fail("continuum.initial.filter",
                       "\"" + to_string(ic.filter) +
                           "\" needs a frame's known noise (kind = \"file\" or \"continuum\")");
        if (ic.smoothing > 0)
            scene.fail("continuum.initial.smoothing",
                       "is the Gaussian filter's length (filter = \"" + to_string(ic.filter) +
                           "\" takes none)");
        if (ic.keep_unstable)
            scene.fail("continuum.initial.keep_unstable",
                       "is the Gaussian filter's (filter = \"" + to_string(ic.filter) + "\")");
    }
    ic.field = read_choice(scene, "continuum.initial.field", "uy", kFields,
                           "must be one of n, T, ux, uy, uz");
    if (ic.field == FieldName::uz && c.system.dimension == 2)
        scene.fail("continuum.initial.field", "uz needs dimension = 3");
    // A mode's wavevector: integers (mode numbers) that the grid resolves below its Nyquist
    // mode; the default is (1, 0[, 0]) in every dimension.
    std::vector<double> wv(static_cast<std::size_t>(c.system.dimension), 0.0);
    wv[0] = 1.0;
    wv = scene.get_doubles("continuum.initial.wavevector", wv);
    if (wv.size() != static_cast<std::size_t>(c.system.dimension))
        scene.fail("continuum.initial.wavevector", "needs one integer per dimension");
    for (double m : wv)
        if (!(m == std::floor(m) && std::abs(m) < h.grid / 2))
            scene.fail("continuum.initial.wavevector",
                       "mode numbers must be integers below grid/2 = " +
                           std::to_string(h.grid / 2) + " in magnitude");
    ic.wavevector.assign(wv.begin(), wv.end());
    if (ic.kind == InitialKind::restart && h.fluctuating)
        scene.fail("continuum.initial.kind", "restarts of fluctuating runs are not supported "
                                             "(their random numbers are not stored)");
    if (from_file) check_initial_file(c);
    return c;
}

WallContinuumConfig read_wall_continuum_config(const Scene& scene) {
    WallContinuumConfig c;
    c.system = read_system(scene, false);
    if (c.system.dimension != 2)
        scene.fail("system.dimension", "walls in the continuum are 2D only so far");
    auto& h = c.hydro;
    h.model = read_gas_model(scene, c.system);
    h.phi0 = c.system.phi;
    h.L = c.system.L;
    h.walls = read_walls(scene, 2);
    // One value for both axes or [across x, along y].
    std::vector<double> g = scene.get_numbers("continuum.grid", {32.0});
    if (g.size() == 1) g.push_back(g[0]);
    if (g.size() != 2) scene.fail("continuum.grid", "one value, or [x, y]");
    for (std::size_t k = 0; k < 2; ++k) {
        if (!(g[k] >= 4 && g[k] <= 512 && g[k] == std::floor(g[k]) &&
              static_cast<int>(g[k]) % 2 == 0))
            scene.fail("continuum.grid",
                       "with walls: even numbers in [4, 512] (Chebyshev intervals across "
                       "walls, Fourier points along the channel), got " +
                           std::to_string(g[k]));
        h.grid[k] = static_cast<int>(g[k]);
    }
    read_switches(scene, h);
    auto& in = c.integrator;
    in.method = read_method(scene, "imex4");
    if (in.method == Method::srk3)
        scene.fail("continuum.integrator", "\"srk3\" is for fluctuating periodic runs");
    read_tolerances(scene, in);
    auto& ic = c.initial;
    static constexpr std::pair<InitialKind, const char*> kinds[] = {
        {InitialKind::rest, "rest"}, {InitialKind::mode, "mode"}, {InitialKind::noise, "noise"}};
    ic.kind = read_choice(scene, "continuum.initial.kind", "rest", kinds,
                          "with walls: \"rest\", \"mode\" or \"noise\"");
    ic.amplitude = scene.get_double("continuum.initial.amplitude", 1e-3);
    if (!(ic.amplitude >= 0 && ic.amplitude < 1))
        scene.fail("continuum.initial.amplitude", "must lie in [0, 1) (relative perturbation)");
    if (ic.kind == InitialKind::mode) {
        static constexpr std::pair<FieldName, const char*> fields[] = {
            {FieldName::n, "n"}, {FieldName::T, "T"}, {FieldName::ux, "ux"}, {FieldName::uy, "uy"}};
        ic.field = read_choice(scene, "continuum.initial.field", "uy", fields,
                               "must be one of n, T, ux, uy");
        const auto wv = scene.get_doubles("continuum.initial.wavevector", {1.0, 0.0});
        if (wv.size() != 2) scene.fail("continuum.initial.wavevector", "needs two mode numbers");
        ic.wavevector.clear();
        for (double w : wv) {
            if (w != std::floor(w) || w < 0)
                scene.fail("continuum.initial.wavevector", "mode numbers are integers >= 0");
            ic.wavevector.push_back(static_cast<int>(w));
        }
    }
    read_schedule(scene, c);
    return c;
}

double auto_cell_size(const physics::GasModel& model, double phi) {
    if (!(model.alpha < 1)) return kAutoCellMax;
    const LinearTheory lt(model, phi);
    const double k_perp = lt.q_perp_star() * std::sqrt(lt.gamma0()); // 1/sigma
    return std::min(kAutoCellPerInverseKperp / k_perp, kAutoCellMax);
}

namespace {
// Only the primes 2, 3, 5 and 7.
bool fft_friendly(int m) {
    for (int p : {2, 3, 5, 7})
        while (m % p == 0) m /= p;
    return m == 1;
}
} // namespace

int auto_grid(double L, double cell) {
    const double need = std::ceil(L / cell - 1e-9);
    if (need > 8192)
        throw InputError("continuum.grid = \"auto\": " + std::to_string(L / cell) + " cells of " +
                         std::to_string(cell) + " sigma a side exceed 8192; set continuum.grid");
    int m = std::max(8, static_cast<int>(need));
    m += (4 - m % 4) % 4;
    while (!fft_friendly(m)) m += 4;
    return m;
}

int grid_dividing(int file_grid, int wanted) {
    int best = file_grid % 4 == 0 ? file_grid : 0;
    for (int g = file_grid; g >= std::max(wanted, 1); --g)
        if (file_grid % g == 0 && g % 4 == 0) best = g;
    return best;
}

std::string grid_note(const ContinuumConfig& c) {
    if (!c.grid_auto) return {};
    const bool frame =
        c.initial.kind == InitialKind::restart || c.initial.kind == InitialKind::continuum;
    const bool file = c.initial.kind == InitialKind::file;
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "granflow: note: continuum.grid = \"auto\": %d cells of %.3g sigma (%sthe "
                  "rule: at most min(%g/k_perp*, %g sigma) = %.3g sigma; docs/tradeoff.md)",
                  c.hydro.grid, c.system.L / c.hydro.grid,
                  frame ? "the frame's grid; " : (file ? "one the file's divides; " : ""),
                  kAutoCellPerInverseKperp, kAutoCellMax, c.grid_auto_cell);
    return buf;
}

std::string knudsen_note(const ContinuumConfig& c) {
    const auto& h = c.hydro;
    if (!(h.knudsen_limit > 0)) return {};
    const double l0 = reduced_units(h.model, c.system.phi, true).l0; // in sigma
    const double cells = h.knudsen_limit * c.system.L / h.grid;
    if (l0 <= cells) return {};
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "granflow: note: the mean free path %.3g sigma exceeds continuum.knudsen_limit "
                  "= %g cells (%.3g sigma): the transport of the mean state is limited too "
                  "(docs/physics.md section 4)",
                  l0, h.knudsen_limit, cells);
    return buf;
}

std::string restart_dynamics(const ContinuumConfig& c) {
    const auto& h = c.hydro;
    const auto& in = c.integrator;
    // In this order (a restart names the first key that differs: the switch before what it
    // switches).
    nlohmann::ordered_json j = {
        {"system.dimension", c.system.dimension},
        {"system.L", c.system.L},
        {"system.phi", c.system.phi},
        {"system.alpha", c.system.alpha},
        {"continuum.transport", physics::to_string(h.model.model)},
        {"continuum.grid", h.grid},
        {"continuum.filter_order", h.filter_order},
        {"continuum.mu_term", h.mu_term},
        {"continuum.viscous_heating", h.viscous_heating},
        {"continuum.cooling", h.cooling},
        {"continuum.energy_equation", h.energy_equation},
        {"continuum.equations", h.linearised ? "linearised" : "nonlinear"},
        {"continuum.threads", h.threads},
        {"continuum.integrator", to_string(in.method)},
        {"continuum.rtol", in.rtol},
        {"continuum.atol", in.atol},
        {"continuum.fixed_step", in.fixed_step},
        {"continuum.fluctuating", h.fluctuating},
        {"continuum.contact_value", physics::contact_value_name(h.model.close_packing)},
        {"continuum.dense_viscosity", physics::dense_viscosity_name(h.model.measured_viscosity)},
        {"continuum.tc", h.tc},
        {"continuum.shock_viscosity", h.shock_viscosity},
        {"continuum.packing_pressure", h.packing_pressure},
        {"continuum.knudsen_limit", h.knudsen_limit},
        {"continuum.book_filter", h.book_filter}};
    if (h.variable_implicit) j["continuum.implicit"] = "variable"; // older files: "constant"
    if (h.fluctuating) j["continuum.fluctuating_rhs"] = h.energy_keeping ? "energy" : "spectral";
    if (h.granular_noise) j["continuum.noise"] = "granular"; // older files: Landau-Lifshitz
    // Without the packed-phase pressure its volume fractions do not matter.
    if (h.packing_pressure > 0) {
        j["continuum.packing_onset"] = h.packing_onset;
        j["continuum.packing_limit"] = h.packing_limit;
    }
    return j.dump();
}

void check_initial_file(ContinuumConfig& c) {
    auto& ic = c.initial;
    const std::string key = "continuum.initial.path";
    if (ic.kind == InitialKind::file) {
        // The field-file reader of the analysis: fields n, g, e, T of a particle run.
        const auto f = analysis::open_field_file(ic.path);
        if (f.kind != analysis::FieldSource::particles)
            fail_file(key, ic.path, "holds no particle fields");
        if (f.d != c.system.dimension)
            fail_file(key, ic.path, "fields of dimension " + std::to_string(f.d));
        // "auto": the rule's grid, or the nearest finer one the file's divides.
        if (c.grid_auto) {
            c.hydro.grid = grid_dividing(f.M, c.hydro.grid);
            if (c.hydro.grid == 0)
                fail_file("continuum.grid", ic.path,
                          "\"auto\": no multiple of 4 divides the file's grid " +
                              std::to_string(f.M) + " (set continuum.grid)");
        }
        if (f.M % c.hydro.grid)
            fail_file("continuum.grid", ic.path,
                      "neither matches nor divides the file's grid " + std::to_string(f.M));
        if (std::abs(f.L / c.system.L - 1.0) > 1e-9)
            fail_file("system.L", ic.path,
                      "does not match the file's box side " + std::to_string(f.L));
        const auto frames = static_cast<std::int64_t>(f.frames());
        const std::int64_t fr = ic.frame < 0 ? frames - 1 : ic.frame;
        if (fr < 0 || fr >= frames)
            fail_file("continuum.initial.frame", ic.path,
                      "the file has " + std::to_string(frames) + " frames");
        ic.frame = fr;
        return;
    }
    if (ic.kind != InitialKind::restart && ic.kind != InitialKind::continuum) return;
    // A continuum start shares with the frame only what gives its state its meaning (the gas,
    // the HCS reference it is scaled by, the equations' variables); the dynamics may differ.
    static const std::set<std::string> meaning = {
        "system.dimension",    "system.L",
        "system.phi",          "system.alpha",
        "continuum.transport", "continuum.contact_value",
        "continuum.equations", "continuum.energy_equation",
        "continuum.grid"};
    const bool other_dynamics = ic.kind == InitialKind::continuum;
    try {
        auto file = h5::File::open(ic.path);
        auto rs = file.root().group("restart");
        const std::int64_t latest = rs.attribute_integer("latest_frame");
        const std::int64_t k = ic.frame < 0 ? latest : ic.frame;
        if (k < 0 || k > latest)
            fail_file("continuum.initial.frame", ic.path,
                      "has restart frames 0 to " + std::to_string(latest));
        ic.frame = k;
        auto fr = rs.group("frame_" + std::to_string(k));
        const auto then = nlohmann::json::parse(fr.attribute_string("dynamics"));
        // "auto" continues on the frame's own grid: a run changes its grid only when asked.
        if (c.grid_auto && then.contains("continuum.grid"))
            c.hydro.grid = then["continuum.grid"].get<int>();
        const auto now = nlohmann::ordered_json::parse(restart_dynamics(c));
        for (const auto& [name, value] : now.items()) {
            if (other_dynamics && !meaning.count(name)) continue;
            // Files from before these keys had none: the same as their defaults.
            static const nlohmann::json defaults = {{"continuum.tc", 0.0},
                                                    {"continuum.shock_viscosity", 0.0},
                                                    {"continuum.packing_pressure", 0.0},
                                                    {"continuum.knudsen_limit", 0.0},
                                                    {"continuum.book_filter", false},
                                                    {"continuum.dense_viscosity", "enskog"},
                                                    {"continuum.fluctuating_rhs", "spectral"}};
            if (!then.contains(name) && defaults.contains(name) && defaults[name] == value)
                continue;
            if (name == "continuum.grid" && then.contains(name)) {
                // Another grid: the state is carried over spectrally (initial_fields.cpp).
                const int g = then[name].get<int>();
                if (g < 4 || g % 4)
                    fail_file(key, ic.path,
                              "restart frame on an invalid grid " + std::to_string(g));
                ic.restart_grid = g;
                continue;
            }
            if (!then.contains(name) || then[name] != value)
                throw InputError(name + " is " + value.dump() + " but " + ic.path +
                                 " was run with " +
                                 (then.contains(name) ? then[name].dump() : "(none)"));
        }
    } catch (const h5::Error& e) {
        fail_file(key, ic.path, e.what());
    } catch (const nlohmann::json::exception&) {
        fail_file(key, ic.path, "unreadable restart settings");
    }
}

} // namespace granflow::continuum
