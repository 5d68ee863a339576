#pragma once
// Periodic box of sides L[k] (a channel's engine box is one sigma longer across its walls),
// divided into a grid of cells of width >= sigma for neighbour search. The cell a particle
// belongs to is tracked by cell-crossing events, not recomputed from its position, so
// round-off in a position can never lose a neighbour (cells are a hair wider than sigma).

#include "vec.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace granflow::particle {

template <int D>
struct PeriodicBox {
    std::array<double, D> L{};
    std::array<int, D> cells{}; // cells along each axis
    std::array<double, D> cell_width{};
    double min_width = 0.0; // the requested width (the cells are at least this wide)

    PeriodicBox() = default;
    // min_cell_width >= sigma (= 1); the grid must have at least 3 cells along every axis so
    // that the 3^d neighbour cells of any cell are distinct.
    PeriodicBox(const std::array<double, D>& sides, double min_cell_width) : L(sides) {
        // As many cells as fit at the requested width (a relative 1e-12 forgives the rounding
        // of L/w when w was computed as L/m), but never narrower than sigma: the cell a hair
        // wider than sigma is what lets membership be tracked by events alone.
        const double w = std::max(min_cell_width, 1.0);
        min_width = w;
        for (int k = 0; k < D; ++k) {
            int& c = cells[k];
            c = static_cast<int>(std::floor(L[k] / w * (1.0 + 1e-12)));
            while (c > 0 && L[k] / c < 1.0 + 1e-9) --c;
            if (c < 3)
                throw std::invalid_argument("box side L = " + std::to_string(L[k]) +
                                            " with cells of width " + std::to_string(w) +
                                            " gives fewer than 3 cells a side (need L > 3 sigma "
                                            "and cell_width <= L/3)");
            cell_width[k] = L[k] / c;
        }
    }
    PeriodicBox(double side, double min_cell_width) : PeriodicBox(filled(side), min_cell_width) {}

    static std::array<double, D> filled(double x) {
        std::array<double, D> a{};
        a.fill(x);
        return a;
    }
    double volume() const {
        double v = 1.0;
        for (int k = 0; k < D; ++k) v *= L[k];
        return v;
    }
    double shortest_side() const { return *std::min_element(L.begin(), L.end()); }

    std::int64_t cell_count() const {
        std::int64_t c = 1;
        for (int k = 0; k < D; ++k) c *= cells[k];
        return c;
    }

    std::int32_t cell_of_coords(const std::array<int, D>& c) const {
        std::int32_t idx = 0;
        for (int k = D - 1; k >= 0; --k) idx = idx * cells[k] + c[k];
        return idx;
    }

    std::array<int, D> coords_of_cell(std::int32_t idx) const {
        std::array<int, D> c{};
        for (int k = 0; k < D; ++k) {
            c[k] = idx % cells[k];
            idx /= cells[k];
        }
        return c;
    }

    // Cell containing a position already wrapped into [0, L).
    std::int32_t cell_of_position(const Vec<D>& r) const {
        std::array<int, D> c{};
        for (int k = 0; k < D; ++k) {
            int ck = static_cast<int>(std::floor(r[k] / cell_width[k]));
            c[k] = std::min(std::max(ck, 0), cells[k] - 1);
        }
        return cell_of_coords(c);
    }

    double wrap(double x, int k) const {
        x = std::fmod(x, L[k]);
        return x < 0.0 ? x + L[k] : x;
    }

    // Minimum-image separation vector a - b.
    Vec<D> separation(const Vec<D>& a, const Vec<D>& b) const {
        Vec<D> d{};
        for (int k = 0; k < D; ++k) {
            d[k] = a[k] - b[k];
            d[k] -= L[k] * std::nearbyint(d[k] / L[k]);
        }
        return d;
    }
};

} // namespace granflow::particle
