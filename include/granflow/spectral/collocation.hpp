#pragma once
// One axis of a tensor-product collocation grid, for the wall-bounded continuum solver:
// Fourier (periodic, equispaced points) or Chebyshev-Gauss-Lobatto (walls at both ends, points
// clustered towards them). Each axis carries its dense differentiation matrix, its quadrature
// weights and its modal exponential filter, so that a solver applies any of them the same way
// along any axis (a matrix product on the lines of that axis).
//
// Matrices are dense and row-major (n x n). At the sizes walls need (up to ~128 points across
// a channel) a dense product, run by Eigen, costs about what an FFT/DCT of the lines does and
// keeps the Chebyshev boundary rows explicit, which is where the wall conditions are imposed.

#include <string>
#include <vector>

namespace granflow::spectral {

struct CollocationAxis {
    enum class Kind { fourier, chebyshev };
    Kind kind = Kind::fourier;
    int n = 0;                  // points (Chebyshev: intervals + 1, both walls included)
    double length = 0.0;        // axis length in the solver's unit
    std::vector<double> x;      // points in [0, length) (Fourier) or [0, length] (Chebyshev)
    std::vector<double> D;      // first derivative d/dx at the points, row-major
    std::vector<double> weight; // quadrature weights: sum_i w_i f(x_i) ~ integral of f
    std::vector<double> filter; // exp(-36 (k/k_max)^p) applied in modal space; empty: none

    // n even, >= 4: the trigonometric interpolant's derivative; the Nyquist mode is removed
    // by the filter (the derivative matrix already gives it zero derivative).
    static CollocationAxis fourier(int n, double length, double filter_order);
    // intervals >= 2: x_j = length (1 - cos(pi j/N))/2, Clenshaw-Curtis weights, filter on the
    // Chebyshev coefficients a_k of the interpolant.
    static CollocationAxis chebyshev(int intervals, double length, double filter_order);

    bool walls() const { return kind == Kind::chebyshev; }
    std::string name() const { return walls() ? "chebyshev" : "fourier"; }
    // Value at x (in [0, length]) of the interpolant through values f at the points.
    double interpolate(const std::vector<double>& f, double at) const;
};

} // namespace granflow::spectral
