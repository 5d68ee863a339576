#pragma once
// Analysis of one frame of grid fields (docs/physics.md sections 3 and 5), the same code for the
// particles' coarse-grained fields and the continuum's: correlation functions G_ab(r),
// structure factors S_ab(k), the vortex diameter xi, flow and thermal energy, the density PDF,
// and the shear-state indicator.

#include "granflow/analysis/structure_factors.hpp"
#include "granflow/physics/gas_model.hpp"

#include <vector>

namespace granflow::analysis {

// n^2 G_ab(r) = (1/V) int dR delta a(R + r) delta b(R), averaged over displacements with |r| in
// bins of width dr up to L/2 (minimum image). G_par = r^ r^ : G_gg and G_perp (per transverse
// direction) come from the momentum density g = n u and are given over T, G_ee over T^2, so
// that all four are O(1) numbers at r = 0 whatever the cooling.
struct Correlations {
    std::vector<double> r;    // bin centres
    std::vector<long> counts; // grid displacements per bin
    double spacing = 0.0;     // the grid's cell size
    double cells = 0.0;       // number of grid cells
    std::vector<double> nn, ee, par, perp;
};
Correlations correlations(const GridFields& f, double temperature, double dr);

// The vortex diameter from G_perp(r). A candidate minimum is a negative bin that is the
// lowest within a window of at least 3 bins and 3 cells either side; its position is the vertex
// of a least-squares parabola over that window. The sampling noise of the frame is
// G_perp(0)/sqrt(cells) (one G_perp(0) of scatter per independent cell).
struct VortexSize {
    // The first candidate deeper than 3 noise units: NaN when there is none within L/2 (an
    // equilibrium-like frame has none).
    double xi = 0;
    // Standard error of that position from the parabola's fit: the scatter of the bins about it
    // over its curvature (delta method on -B/2A); large where the minimum is flat. NaN with xi.
    double error = 0;
    // The deepest candidate within L/2 whether or not it clears the noise, and its depth in
    // noise units (< 3: not significant); NaN and 0 when G_perp has no negative minimum.
    double deepest = 0, significance = 0;
};
VortexSize vortex_size(const Correlations& c);
double vortex_diameter(const Correlations& c); // vortex_size(c).xi

struct FrameAnalysis {
    double temperature = 0;         // mean thermal T per particle, (2/d)(E - flow)/N
    double flow_fraction = 0;       // flow kinetic energy sum(g^2/2n) over the total
    double density_contrast = 0;    // std(n)/mean(n) over cells
    double dense_mass_fraction = 0; // mass in cells with n > threshold * mean(n)
    double shear_fraction = 0;      // flow energy in transverse modes with |k| = 2 pi/L
    double xi = 0;
    VortexSize vortex; // xi with its error, and the deepest minimum with its significance
    // The frame's Enskog collision count rate, sum over cells of n omega(n, T) (docs/physics.md
    // section 2, with the run's contact value), over the mean-field rate N omega(<n>, <T>):
    // how much the resolved clustering speeds up the collision clock tau.
    double clock_ratio = 0;
    Correlations G;
    ShellSpectra S;
    std::vector<double> pdf_edges, pdf; // density PDF of n/mean(n), normalised to unit area
};

struct AnalysisOptions {
    double dr = 1.0;              // correlation bin width (sigma)
    double dense_threshold = 2.0; // "dense" cells: n above this multiple of the mean
    double pdf_max = 6.0;         // density PDF range [0, pdf_max) in units of the mean
    int pdf_bins = 60;
    // The gas model of the run whose frame this is (FieldFile::model): its contact value
    // enters the frame's Enskog collision rate. Its dimension must be the frame's.
    physics::GasModel model;
};

// f.energy must hold the kinetic energy density (lab frame).
FrameAnalysis analyse_frame(const GridFields& f, const AnalysisOptions& options);

} // namespace granflow::analysis
