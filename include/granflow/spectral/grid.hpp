#pragma once
// A periodic box of side L on an n^d grid with its wavenumbers, spectral derivatives and
// products free of quadratic aliasing (3/2 padding, docs/physics.md section 8).
//
// Spectral coefficients follow FFTW's unnormalised convention: f_hat = sum_x f(x) e^{-ikx}.
// On several ranks every field is a slab of the slowest index (fft.hpp) and every per-point
// or per-mode array here is the rank's own; the padded products exchange the modes between
// the two grids' slabs (collective calls).

#include "granflow/spectral/fft.hpp"

#include <memory>
#include <vector>

namespace granflow::spectral {

class PeriodicGrid {
  public:
    // n divisible by 4 (so that the 3/2-padded grid is even).
    // padded = false: derivatives and transforms only, no padded products.
    PeriodicGrid(int dimension, int n, double L, int threads = 1, bool measure = false,
                 const parallel::Communicator& comm = parallel::Communicator::single(),
                 bool padded = true);

    int dimension() const { return d_; }
    int points_per_side() const { return n_; }
    double side() const { return L_; }
    double spacing() const { return L_ / n_; }
    std::size_t real_size() const { return fft_.real_size(); } // this rank's
    std::size_t spectral_size() const { return fft_.spectral_size(); }
    std::size_t global_real_size() const { return fft_.global_real_size(); }
    const parallel::Communicator& communicator() const { return fft_.communicator(); }
    // Whether this rank holds the k = 0 mode (spectral index 0), and the points of all ranks
    // on the padded grid.
    bool holds_mean_mode() const { return fft_.first_row() == 0 && fft_.local_rows() > 0; }
    std::size_t global_padded_size() const { return padded_ ? padded_->global_real_size() : 0; }
    const RealFft& fft() const { return fft_; }

    // Wavenumber component along axis (0 = x) of spectral index s, and |k|^2.
    double k(int axis, std::size_t s) const { return k_[static_cast<std::size_t>(axis)][s]; }
    double k_squared(std::size_t s) const { return k2_[s]; }
    double k_max() const; // largest resolved |k_axis| = pi n / L
    // The derivative's symbol along axis: k_axis, or after use_compact_derivatives() the
    // compact difference's (2/h) sin(k_axis h/2) prod_(m != axis) cos(k_m h/2), the symbol
    // of the difference from the cells' corners to the cells (fluctuating runs: their random
    // fluxes live on the corners, and fluctuation-dissipation balance needs the same operator
    // in the deterministic dissipation, docs/physics.md section 4).
    double dk(int axis, std::size_t s) const { return dk_[static_cast<std::size_t>(axis)][s]; }
    void use_compact_derivatives();
    // Nyquist modes (k_axis = -pi n/L on any axis) carry no odd derivative.
    bool nyquist(std::size_t s) const { return nyquist_[s] != 0; }

    RealField real_field(double value = 0.0) const { return RealField(real_size(), value); }
    SpectralField spectral_field() const { return SpectralField(spectral_size()); }

    // out = i dk_axis f (Nyquist zeroed, so that the derivative of a real field stays real).
    void derivative(const SpectralField& f, int axis, SpectralField& out) const;
    // The product a b, truncated to this grid without aliasing: a and b are interpolated onto
    // a (3n/2)^d grid, multiplied there, transformed and truncated.
    void dealiased_product(const SpectralField& a, const SpectralField& b,
                           SpectralField& out) const;
    // Spectral (n grid) -> physical values on the padded grid, and back (truncating).
    void to_padded(const SpectralField& f, RealField& out) const;
    void from_padded(const RealField& f, SpectralField& out) const;
    // The same on raw spectral arrays of spectral_size() values; to_padded can take the
    // derivative along `axis` on the way (i k_axis f, Nyquist zeroed) at no extra pass.
    void to_padded(const std::complex<double>* f, RealField& out, int axis = -1) const;
    void from_padded(const RealField& f, std::complex<double>* out) const;
    const RealFft& padded_fft() const { return *padded_; }

  private:
    // The slabs of both grids on every rank, and the exchange of the resolved modes between
    // them (distributed runs only).
    struct Slabs {
        std::vector<int> first, rows, pfirst, prows;
    };
    Slabs slabs_;
    int owner(const std::vector<int>& first, const std::vector<int>& rows, int row) const;
    // One direction of the padded products' exchange, fixed by the slabs: each plane's
    // destination rank (-1: no resolved modes), the values sent to and received from every
    // rank, where each destination's values start in send_, and the totals.
    struct Exchange {
        std::vector<int> destination, send, recv;
        std::vector<std::size_t> offset;
        std::size_t sent = 0, received = 0;
    };
    Exchange up_, down_; // n-grid -> padded, padded -> n-grid
    Exchange plan_exchange(const std::vector<int>& first, const std::vector<int>& rows,
                           std::vector<int> destination) const;
    void plan_exchanges();
    // The spectral layout both exchanges walk: ranks, this rank, the half-spectrum widths of
    // the two grids, the resolved modes per row, and rows per plane of each grid.
    struct SlabLayout {
        std::size_t ranks, me, hx, hm, half;
        int inner, pinner;
    };
    SlabLayout slab_layout() const;
    void to_padded_distributed(const std::complex<double>* f, RealField& out, int axis) const;
    void from_padded_distributed(const RealField& f, std::complex<double>* out) const;
    mutable std::vector<double> send_, recv_;
    int d_, n_;
    double L_;
    RealFft fft_;
    std::unique_ptr<RealFft> padded_;
    int m_;                                   // padded points per side
    std::vector<std::vector<double>> k_, dk_; // wavenumbers, the derivative's symbols
    std::vector<double> k2_;
    std::vector<char> nyquist_;
    std::vector<std::size_t> padded_index_; // n-grid spectral index -> padded spectral index
    std::vector<long> row_source_;          // padded row -> n-grid row holding its modes, or -1
    mutable SpectralField pad_a_, pad_b_;
    mutable RealField real_a_, real_b_;
};

} // namespace granflow::spectral
