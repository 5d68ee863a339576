#pragma once
// Small fixed-size vectors for positions and velocities in d = 2 or 3 dimensions.

#include <array>

namespace granflow::particle {

template <int D>
using Vec = std::array<double, D>;

template <int D>
inline double dot(const Vec<D>& a, const Vec<D>& b) {
    double s = 0.0;
    for (int k = 0; k < D; ++k) s += a[k] * b[k];
    return s;
}

} // namespace granflow::particle
