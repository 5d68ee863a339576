#pragma once
// Cell occupancy for neighbour search: each cell holds its particles in a fixed number of slots,
// so a neighbourhood is gathered by copying whole slot blocks (no pointer chasing, no branch per
// particle). The capacity is exact, not a guess: a cell of width w split into k^d sub-cells
// whose diagonal w sqrt(d)/k is below sigma can hold at most one centre in each, so at most
// k^d non-overlapping particles fit (k = 2 for sigma <= w < sigma sqrt(2) in 2D: 4 slots).

#include "huge_pages.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace granflow::particle {

class CellList {
  public:
    static int capacity_for(double cell_width, int dimension) {
        const int k =
            static_cast<int>(std::floor(cell_width * std::sqrt(dimension) / (1.0 - 1e-6))) + 1;
        int cap = 1;
        for (int d = 0; d < dimension; ++d) cap *= k;
        return cap;
    }

    void reset(std::size_t cells, int capacity) {
        if (capacity > 65535)
            throw std::invalid_argument("cells of this width would hold up to " +
                                        std::to_string(capacity) +
                                        " particles; use narrower cells");
        stride_ = (capacity + 3) / 4 * 4; // whole 16-byte blocks
        capacity_ = capacity;
        slots_.assign(cells * static_cast<std::size_t>(stride_), -1);
    }

    int stride() const { return stride_; }
    // A cell's particles fill its first slots and the rest hold -1, so the count is read from
    // the slot block itself: a neighbourhood costs one memory line per cell row, not two.
    static int occupied(const std::int32_t* s, int stride) {
        int c = 0;
        for (int k = 0; k < stride; ++k) c += s[k] >= 0;
        return c;
    }
    int count(std::int32_t cell) const { return occupied(slots(cell), stride_); }
    // Copies a slot block of Stride entries (starting at s) to out and returns its count; the
    // usual blocks (4 slots in 2D, 8 in 3D) in one vector load, counted from its sign mask
    // (a scalar count made the in-cache engine 3% slower). The stride as a template argument
    // lets a caller's loop over cells keep everything in registers (engine.cpp, gather).
    template <int Stride>
    static int copy_block(const std::int32_t* s, std::int32_t* out) {
#if defined(__SSE2__)
        if constexpr (Stride == 4) {
            const __m128i block = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s));
            _mm_storeu_si128(reinterpret_cast<__m128i*>(out), block);
            return std::popcount(static_cast<unsigned>(
                _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(block, _mm_set1_epi32(-1))))));
        }
#endif
#if defined(__AVX2__)
        if constexpr (Stride == 8) {
            const __m256i block = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s));
            _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), block);
            return std::popcount(static_cast<unsigned>(_mm256_movemask_ps(
                _mm256_castsi256_ps(_mm256_cmpgt_epi32(block, _mm256_set1_epi32(-1))))));
        }
#endif
        return copy_block(s, out, Stride);
    }
    // Any stride (cells widened for a fast flow hold more slots).
    static int copy_block(const std::int32_t* s, std::int32_t* out, int stride) {
        for (int k = 0; k < stride; ++k) out[k] = s[k];
        return occupied(s, stride);
    }
    const std::int32_t* slots(std::int32_t cell) const {
        return slots_.data() + static_cast<std::size_t>(cell) * static_cast<std::size_t>(stride_);
    }

    void insert(std::int32_t cell, std::int32_t i) {
        std::int32_t* s = block(cell);
        const int c = occupied(s, stride_);
        if (c >= capacity_)
            throw std::logic_error("cell " + std::to_string(cell) +
                                   " over capacity: particles overlap");
        s[c] = i;
    }

    void remove(std::int32_t cell, std::int32_t i) {
        std::int32_t* s = block(cell);
        const int c = occupied(s, stride_);
        for (int k = 0; k < c; ++k)
            if (s[k] == i) {
                s[k] = s[c - 1];
                s[c - 1] = -1;
                return;
            }
        throw std::logic_error("particle " + std::to_string(i) + " missing from its cell");
    }

    std::size_t memory_bytes() const {
        return slots_.capacity() * sizeof(std::int32_t);
    }

  private:
    int stride_ = 4, capacity_ = 4;
    std::int32_t* block(std::int32_t cell) {
        return slots_.data() + static_cast<std::size_t>(cell) * static_cast<std::size_t>(stride_);
    }
    HugeVector<std::int32_t> slots_;
};

} // namespace granflow::particle
