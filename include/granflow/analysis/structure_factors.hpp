#pragma once
// Shell-averaged structure factors of fields on a periodic grid (docs/physics.md section 3), one
// implementation for the particles' coarse-grained fields and the continuum's fields.
//
// With a(k) = integral d^d r e^{-ik.r} delta a(r) (a cell sum times the cell volume) and
// N = n V particles, S_ab(k) = <a(k) b(k)^*>/N averaged over the shell |k| ~ m 2 pi/L:
//   S_nn   from delta n = n - <n>                              (1 for an ideal gas)
//   S_par  from the momentum density along k-hat, over T      (1 in equilibrium)
//   S_perp from the momentum density across k, per transverse direction, over T
//   S_ee   from n delta e = E - n <E>/<n>, over T^2           ((d/2) in an ideal gas)
// T is the temperature the velocity and energy spectra are measured in (the mean T of the
// frame for particles, T_H for the continuum in its own units).

#include <cstddef>
#include <vector>

namespace granflow::analysis {

struct GridFields {
    int d = 2;
    int M = 0;                  // points per side
    double L = 0.0;             // box side
    std::vector<double> n;      // number density, M^d values, x fastest
    std::vector<double> g;      // momentum density, d components interleaved per point
    std::vector<double> energy; // energy density (kinetic, lab frame); may be empty
};

struct ShellSpectra {
    std::vector<double> k;   // shell centres m 2 pi/L, m = 1 .. M/2
    std::vector<long> modes; // wavevectors in each shell (both halves of the spectrum)
    std::vector<double> nn, par, perp, ee; // ee empty when no energy density was given
};

ShellSpectra structure_factors(const GridFields& f, double temperature);

// The same fields on a grid `factor` times coarser per side (f.M divisible by factor): each
// coarse cell holds the mean density, momentum and energy density of its factor^d cells. For
// fields binned per cell (the particles' "bin" kernel) this is exactly what binning on the
// coarse grid gives, so grids of different cell size can start from one sample.
GridFields block_average(const GridFields& f, int factor);
// Per cell, T = (2/d)(e - u^2/2) with e = energy/n and u = g/n (0 in empty cells): the
// particles' cell temperature (particle/observables.cpp) of fields with an energy density.
std::vector<double> cell_temperature(const GridFields& f);

} // namespace granflow::analysis
