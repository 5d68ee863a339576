#pragma once
// Least-squares straight line y = intercept + slope x, for the particles' measurements that fit
// a decay rate (shear_mode.cpp, hcs_noise.cpp).

#include <cstddef>
#include <vector>

namespace granflow::particle {

struct LineFit {
    double intercept = 0.0, slope = 0.0;
};

inline LineFit line_fit(const std::vector<double>& x, const std::vector<double>& y) {
    const double n = static_cast<double>(x.size());
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        sx += x[i];
        sy += y[i];
        sxx += x[i] * x[i];
        sxy += x[i] * y[i];
    }
    LineFit f;
    f.slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    f.intercept = (sy - f.slope * sx) / n;
    return f;
}

} // namespace granflow::particle
