#pragma once
// The continuum's configuration, read once from a scene and checked there: every mode is an
// enum, every file an initial state comes from is opened and checked against the scene here,
// and the runners (continuum_run, wall_run, initial_fields) receive these values, never the
// Scene. A bad value throws InputError naming the key (or the file) and the value.

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/time_integrator.hpp"
#include "granflow/continuum/wall_hydrodynamics.hpp"
#include "granflow/system.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace granflow {
class Scene;
}

namespace granflow::continuum {

// continuum.initial.kind. Periodic: noise (equilibrium statistics), mode, hcs, file (a
// particle run's coarse-grained fields), restart (a frame of an earlier continuum.h5, the same
// dynamics), continuum (such a frame's state continued with other dynamics: a fluctuating
// run's frame run on deterministic, with the cluster closure, another integrator). With walls:
// rest (the walls' rest state), mode (one wall-compatible mode), noise (random low modes).
enum class InitialKind { noise, mode, hcs, file, restart, continuum, rest };
std::string to_string(InitialKind kind);

// continuum.initial.field of a mode start.
enum class FieldName { n, ux, uy, uz, T };
// Index of the field among the unknowns (a, u_x..u_d, b) in d dimensions.
std::size_t field_index(FieldName field, int d);

// continuum.initial.filter (and coupling.filter): how a start removes the sampling noise of
// coarse-grained fields (handover_filter.hpp).
enum class HandoverFilter { gaussian, wiener, subtraction };
std::string to_string(HandoverFilter filter);
// Reads `key` (absent: `fallback`); a word that names no filter fails naming the key.
HandoverFilter read_handover_filter(const Scene& scene, const std::string& key,
                                    HandoverFilter fallback = HandoverFilter::gaussian);

struct InitialCondition {
    InitialKind kind = InitialKind::noise;
    double amplitude = 1.0;          // noise: multiple of the equilibrium standard deviations
    FieldName field = FieldName::uy; // mode
    std::vector<int> wavevector{1, 0};
    double smoothing = 0.0; // noise, file: Gaussian smoothing length in sigma (0: none)
    // noise, file: smooth only above the linearly unstable shells (|k| above the larger of the
    // linear theory's k_perp* and k_H*), exp(-(k^2 - k_c^2) s^2/2), and leave those the
    // instability grows from as they are.
    bool keep_unstable = false;
    // wiener, subtraction: file and continuum starts only (their noise is known).
    HandoverFilter filter = HandoverFilter::gaussian;
    std::string path;        // file: particles.h5; restart, continuum: continuum.h5
    std::int64_t frame = -1; // file, restart, continuum: frame index (-1: the last)
    // restart: the grid the frame was run on (set by check_initial_file); a restart onto
    // another grid carries the state over by spectral truncation or zero padding.
    int restart_grid = 0;
};

// The scene as written and after --set, stored in every output (every output is a restart).
struct SceneText {
    std::string as_written, effective;
};

// The cluster closure's defaults (docs/physics.md section 4, "The clustered state"): the shock
// viscosity's c_q and the packed-phase pressure's K, on unless a scene sets them to 0.
inline constexpr double kDefaultShockViscosity = 10.0;
inline constexpr double kDefaultPackingPressure = 30.0;
// The Knudsen limit of the transport, in grid cells (local_terms.hpp), on with the closure.
inline constexpr double kDefaultKnudsenLimit = 1.0;

// What the periodic and the wall-bounded runs share.
struct RunSettings {
    SystemConfig system;
    double tau_end = 0.0;
    IntegratorConfig integrator;
    InitialCondition initial;
    std::vector<double> fields_tau; // sorted
    double series_dtau = 1.0;
    double max_energy_error = 0.1; // stop when the energy balance is broken by more
    SceneText scene;
};

struct ContinuumConfig : RunSettings {
    HydroOptions hydro;
    // continuum.grid = "auto" (or left out): hydro.grid was chosen by auto_grid; a file start
    // then takes a grid that divides the file's, a restart the frame's own grid.
    bool grid_auto = false;
    double grid_auto_cell = 0.0; // the rule's cell in sigma (auto_cell_size), when grid_auto
};

struct WallContinuumConfig : RunSettings {
    WallHydroOptions hydro;
};

// The default cell size of periodic runs: h = min(kAutoCellPerInverseKperp / k_perp*,
// kAutoCellMax), with k_perp* the linear theory's shear threshold at the mean state. Measured on
// one sample each (docs/tradeoff.md, "The default cell size"): at epsilon = 0.1 (2/k_perp* = 8
// sigma) E, xi and the density statistics on 7.8 sigma cells agree with 3.9 sigma cells
// within 10 % through the vortex phase; at epsilon = 0.025 (2/k_perp* = 16 sigma) E still does
// on 15.6 sigma cells, xi only within 18 %, and on 7.8 sigma within 3 %. So no cell coarser than
// 8 sigma has been shown to converge, and the rule takes the smaller of the two; an elastic gas
// (no k_perp*) gets kAutoCellMax.
inline constexpr double kAutoCellPerInverseKperp = 2.0;
inline constexpr double kAutoCellMax = 8.0; // sigma
// The rule's cell size in sigma.
double auto_cell_size(const physics::GasModel& model, double phi);
// The grid for a box of side L with cells of at most `cell` sigma: the smallest multiple of 4
// (at least 8) whose prime factors are 2, 3, 5 and 7 (sizes FFTW transforms fastest). Throws
// InputError naming continuum.grid above 8192.
int auto_grid(double L, double cell);
// A start from particle fields on file_grid cells a side: the coarsest multiple of 4 that
// divides file_grid and is at least `wanted`; file_grid itself when none is (0 when file_grid
// is no multiple of 4 either).
int grid_dividing(int file_grid, int wanted);

// True when the scene's [boundary] has walls (then the continuum is the wall solver).
bool has_walls(const Scene& scene);
ContinuumConfig read_continuum_config(const Scene& scene);
WallContinuumConfig read_wall_continuum_config(const Scene& scene);

// Checks a file start against the configuration and resolves its frame (-1: the last): a
// particles.h5 frame (kind file) must hold fields on this grid (or one it divides) and box; a
// continuum.h5 restart frame must have been run with the same dynamics (restart_dynamics, key
// by key), except continuum.grid: a restart may change the grid (the run coarsens or refines).
// read_continuum_config calls it; a coupled run calls it again once the particles wrote their
// file. Throws InputError naming the key and the file.
void check_initial_file(ContinuumConfig& config);

// A one-line note when the Knudsen limit acts at the mean state itself (the mean free path at
// phi exceeds continuum.knudsen_limit cells), so that the linear modes are the limited
// transport's, not Enskog's; empty otherwise.
std::string knudsen_note(const ContinuumConfig& config);
// A one-line note of the grid the rule chose (grid_auto), with its cell and the rule's; empty
// when the scene set the grid.
std::string grid_note(const ContinuumConfig& config);

// Everything a restart must share with the run it continues for the steps to repeat exactly,
// as scene keys and values (stored in every restart frame).
std::string restart_dynamics(const ContinuumConfig& config);

} // namespace granflow::continuum
