#include "granflow/spectral/grid.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace granflow::spectral {

namespace {
std::vector<int> cube(int d, int n) {
    return std::vector<int>(static_cast<std::size_t>(d), n);
}
// Signed wavenumber index of position j along a full (not halved) axis of length n.
int signed_index(int j, int n) {
    return j <= n / 2 ? j : j - n;
}
} // namespace

PeriodicGrid::PeriodicGrid(int dimension, int n, double L, int threads, bool measure)
    : d_(dimension), n_(n), L_(L), fft_(cube(dimension, n), threads, measure), m_(3 * n / 2) {
    if (n % 4)
        throw std::invalid_argument("grid points per side must be divisible by 4, got " +
                                    std::to_string(n));
    if (!(L > 0)) throw std::invalid_argument("box side must be positive");
    padded_ = std::make_unique<RealFft>(cube(dimension, m_), threads, measure);
    const std::size_t ns = fft_.spectral_size();
    k_.assign(static_cast<std::size_t>(d_), std::vector<double>(ns));
    k2_.assign(ns, 0.0);
    nyquist_.assign(ns, 0);
    padded_index_.assign(ns, 0);
    const int hx = n_ / 2 + 1, hm = m_ / 2 + 1;
    const double dk = 2.0 * std::numbers::pi / L_;
    const int ny = d_ >= 2 ? n_ : 1, nz = d_ == 3 ? n_ : 1;
    for (int z = 0; z < nz; ++z)
        for (int y = 0; y < ny; ++y)
            for (int x = 0; x < hx; ++x) {
                const std::size_t s = (static_cast<std::size_t>(z) * ny + y) * hx + x;
                const int iy = signed_index(y, n_), iz = d_ == 3 ? signed_index(z, n_) : 0;
                const int idx[3] = {x, iy, iz};
                double k2 = 0.0;
                bool nyq = false;
                for (int a = 0; a < d_; ++a) {
                    // The Nyquist index n/2 is kept at +n/2 for |k|^2 but has no odd derivative.
                    const double ka = dk * idx[a];
                    k_[static_cast<std::size_t>(a)][s] = ka;
                    k2 += ka * ka;
                    nyq = nyq || std::abs(idx[a]) == n_ / 2;
                }
                k2_[s] = k2;
                nyquist_[s] = nyq;
                // Position of the same mode on the padded grid.
                const int py = iy < 0 ? iy + m_ : iy, pz = iz < 0 ? iz + m_ : iz;
                padded_index_[s] =
                    (static_cast<std::size_t>(pz) * (d_ >= 2 ? m_ : 1) + py) * hm + x;
            }
    // Padded rows (fixed y, z) that carry n-grid modes, and which n-grid row; Nyquist rows
    // (y or z index n/2) and the padding rows stay zero.
    const int pm_y = d_ >= 2 ? m_ : 1, pm_z = d_ == 3 ? m_ : 1;
    row_source_.assign(static_cast<std::size_t>(pm_y) * static_cast<std::size_t>(pm_z), -1);
    auto source = [&](int p) { // padded index -> n-grid index, or -1
        const int sgn = p <= m_ / 2 ? p : p - m_;
        if (std::abs(sgn) >= n_ / 2) return -1;
        return sgn < 0 ? sgn + n_ : sgn;
    };
    for (int pz = 0; pz < pm_z; ++pz)
        for (int py = 0; py < pm_y; ++py) {
            const int sy = source(py), sz = d_ == 3 ? source(pz) : 0;
            if (sy < 0 || sz < 0) continue;
            row_source_[static_cast<std::size_t>(pz) * pm_y + py] = static_cast<long>(sz) * ny + sy;
        }
    pad_a_.resize(padded_->spectral_size());
    pad_b_.resize(padded_->spectral_size());
}

double PeriodicGrid::k_max() const {
    return std::numbers::pi * n_ / L_;
}

void PeriodicGrid::derivative(const SpectralField& f, int axis, SpectralField& out) const {
    out.resize(f.size());
    const auto& ka = k_[static_cast<std::size_t>(axis)];
    for (std::size_t s = 0; s < f.size(); ++s)
        out[s] = nyquist_[s] ? std::complex<double>(0.0) : std::complex<double>(0.0, ka[s]) * f[s];
}

void PeriodicGrid::to_padded(const SpectralField& f, RealField& out) const {
    to_padded(f.data(), out);
}

void PeriodicGrid::to_padded(const std::complex<double>* f, RealField& out, int axis) const {
    // Same function on the finer grid: coefficients scale with the number of points, (m/n)^d,
    // and the inverse transform's 1/m^d is folded in here, so the factor is 1/n^d. Row by row
    // (rows are contiguous x runs): each padded coefficient is written once, data or zero.
    const double scale = 1.0 / std::pow(static_cast<double>(n_), d_);
    const std::size_t hx = static_cast<std::size_t>(n_ / 2 + 1),
                      hm = static_cast<std::size_t>(m_ / 2 + 1);
    const std::size_t nx = static_cast<std::size_t>(n_ / 2); // x = n/2 is Nyquist: zero
    const std::vector<double>* ka = axis < 0 ? nullptr : &k_[static_cast<std::size_t>(axis)];
    std::complex<double>* dst = pad_a_.data();
    for (std::size_t row = 0; row < row_source_.size(); ++row, dst += hm) {
        const long src = row_source_[row];
        std::size_t x = 0;
        if (src >= 0) {
            const std::size_t s0 = static_cast<std::size_t>(src) * hx;
            if (!ka)
                for (; x < nx; ++x) dst[x] = scale * f[s0 + x];
            else
                for (; x < nx; ++x)
                    dst[x] = std::complex<double>(0.0, scale * (*ka)[s0 + x]) * f[s0 + x];
        }
        for (; x < hm; ++x) dst[x] = 0.0;
    }
    padded_->backward_unnormalised_destroying(pad_a_, out);
}

void PeriodicGrid::from_padded(const RealField& f, SpectralField& out) const {
    out.resize(fft_.spectral_size());
    from_padded(f, out.data());
}

void PeriodicGrid::from_padded(const RealField& f, std::complex<double>* out) const {
    padded_->forward(f, pad_b_);
    const double scale = std::pow(static_cast<double>(n_) / m_, d_);
    const std::size_t ns = fft_.spectral_size();
    for (std::size_t s = 0; s < ns; ++s)
        out[s] = nyquist_[s] ? std::complex<double>(0.0) : scale * pad_b_[padded_index_[s]];
}

void PeriodicGrid::dealiased_product(const SpectralField& a, const SpectralField& b,
                                     SpectralField& out) const {
    to_padded(a, real_a_);
    to_padded(b, real_b_);
    for (std::size_t i = 0; i < real_a_.size(); ++i) real_a_[i] *= real_b_[i];
    from_padded(real_a_, out);
}

} // namespace granflow::spectral
