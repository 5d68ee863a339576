#pragma once
// Periodic cubic box of side L, divided into a grid of cells of width >= sigma for neighbour
// search. The cell a particle belongs to is tracked by cell-crossing events, not recomputed from
// its position, so round-off in a position can never lose a neighbour (cells are a hair wider
// than sigma).

#include "vec.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace granflow::particle {

template <int D>
struct PeriodicBox {
    double L = 0.0;
    int cells_per_side = 0;
    double cell_width = 0.0;

    PeriodicBox() = default;
    // min_cell_width >= sigma (= 1); the grid must have at least 3 cells a side so that the
    // 3^d neighbour cells of any cell are distinct.
    PeriodicBox(double side, double min_cell_width) : L(side) {
        // As many cells as fit at the requested width (a relative 1e-12 forgives the rounding
        // of L/w when w was computed as L/m), but never narrower than sigma: the cell a hair
        // wider than sigma is what lets membership be tracked by events alone.
        const double w = std::max(min_cell_width, 1.0);
        cells_per_side = static_cast<int>(std::floor(L / w * (1.0 + 1e-12)));
        while (cells_per_side > 0 && L / cells_per_side < 1.0 + 1e-9) --cells_per_side;
        if (cells_per_side < 3)
            throw std::invalid_argument("box side L = " + std::to_string(L) +
                                        " with cells of width " + std::to_string(w) +
                                        " gives fewer than 3 cells a side (need L > 3 sigma and "
                                        "cell_width <= L/3)");
        cell_width = L / cells_per_side;
    }

    std::int64_t cell_count() const {
        std::int64_t c = 1;
        for (int k = 0; k < D; ++k) c *= cells_per_side;
        return c;
    }

    std::int32_t cell_of_coords(const std::array<int, D>& c) const {
        std::int32_t idx = 0;
        for (int k = D - 1; k >= 0; --k) idx = idx * cells_per_side + c[k];
        return idx;
    }

    std::array<int, D> coords_of_cell(std::int32_t idx) const {
        std::array<int, D> c{};
        for (int k = 0; k < D; ++k) {
            c[k] = idx % cells_per_side;
            idx /= cells_per_side;
        }
        return c;
    }

    // Cell containing a position already wrapped into [0, L).
    std::int32_t cell_of_position(const Vec<D>& r) const {
        std::array<int, D> c{};
        for (int k = 0; k < D; ++k) {
            int ck = static_cast<int>(std::floor(r[k] / cell_width));
            c[k] = std::min(std::max(ck, 0), cells_per_side - 1);
        }
        return cell_of_coords(c);
    }

    double wrap(double x) const {
        x = std::fmod(x, L);
        return x < 0.0 ? x + L : x;
    }

    // Minimum-image separation vector a - b.
    Vec<D> separation(const Vec<D>& a, const Vec<D>& b) const {
        Vec<D> d{};
        for (int k = 0; k < D; ++k) {
            d[k] = a[k] - b[k];
            d[k] -= L * std::nearbyint(d[k] / L);
        }
        return d;
    }
};

} // namespace granflow::particle
