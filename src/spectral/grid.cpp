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
int padded_of(int j, int n, int m) { // n-grid index -> padded index, or -1 (Nyquist)
    const int sgn = signed_index(j, n);
    if (std::abs(sgn) >= n / 2) return -1;
    return sgn < 0 ? sgn + m : sgn;
}
int source_of(int p, int n, int m) { // padded index -> n-grid index, or -1
    const int sgn = signed_index(p, m);
    if (std::abs(sgn) >= n / 2) return -1;
    return sgn < 0 ? sgn + n : sgn;
}
} // namespace

PeriodicGrid::PeriodicGrid(int dimension, int n, double L, int threads, bool measure,
                           const parallel::Communicator& comm, bool padded)
    : d_(dimension), n_(n), L_(L), fft_(cube(dimension, n), threads, measure, comm), m_(3 * n / 2) {
    if (n % 4)
        throw std::invalid_argument("grid points per side must be divisible by 4, got " +
                                    std::to_string(n));
    if (!(L > 0)) throw std::invalid_argument("box side must be positive");
    if (padded) padded_ = std::make_unique<RealFft>(cube(dimension, m_), threads, measure, comm);
    const std::size_t ns = fft_.spectral_size();
    k_.assign(static_cast<std::size_t>(d_), std::vector<double>(ns));
    k2_.assign(ns, 0.0);
    nyquist_.assign(ns, 0);
    const bool distributed = comm.distributed();
    if (!distributed) padded_index_.assign(ns, 0);
    const int hx = n_ / 2 + 1, hm = m_ / 2 + 1;
    const double dk = 2.0 * std::numbers::pi / L_;
    // This rank's slab of the slowest index (y in 2D, z in 3D): all of it on one rank.
    const int z0 = d_ == 3 ? fft_.first_row() : 0, nzl = d_ == 3 ? fft_.local_rows() : 1;
    const int y0 = d_ == 2 ? fft_.first_row() : 0, nyl = d_ == 2 ? fft_.local_rows() : n_;
    for (int zl = 0; zl < nzl; ++zl)
        for (int yl = 0; yl < nyl; ++yl)
            for (int x = 0; x < hx; ++x) {
                const int y = y0 + yl, z = z0 + zl;
                const std::size_t s = (static_cast<std::size_t>(zl) * nyl + yl) * hx + x;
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
                if (distributed) continue;
                // Position of the same mode on the padded grid.
                const int py = iy < 0 ? iy + m_ : iy, pz = iz < 0 ? iz + m_ : iz;
                padded_index_[s] =
                    (static_cast<std::size_t>(pz) * (d_ >= 2 ? m_ : 1) + py) * hm + x;
            }
    dk_ = k_;
    if (!padded_) return;
    pad_a_.resize(padded_->spectral_size());
    pad_b_.resize(padded_->spectral_size());
    if (distributed) {
        // Every rank's slabs of both grids (each rank fills its own entries, the sum fills all).
        const auto P = static_cast<std::size_t>(comm.size()),
                   r = static_cast<std::size_t>(comm.rank());
        std::vector<double> t(4 * P, 0.0);
        t[r] = fft_.first_row();
        t[P + r] = fft_.local_rows();
        t[2 * P + r] = padded_->first_row();
        t[3 * P + r] = padded_->local_rows();
        comm.sum(t.data(), t.size());
        for (std::size_t q = 0; q < P; ++q) {
            slabs_.first.push_back(static_cast<int>(t[q]));
            slabs_.rows.push_back(static_cast<int>(t[P + q]));
            slabs_.pfirst.push_back(static_cast<int>(t[2 * P + q]));
            slabs_.prows.push_back(static_cast<int>(t[3 * P + q]));
        }
        plan_exchanges();
        return;
    }
    // Padded rows (fixed y, z) that carry n-grid modes, and which n-grid row; Nyquist rows
    // (y or z index n/2) and the padding rows stay zero.
    const int ny = d_ >= 2 ? n_ : 1;
    const int pm_y = d_ >= 2 ? m_ : 1, pm_z = d_ == 3 ? m_ : 1;
    row_source_.assign(static_cast<std::size_t>(pm_y) * static_cast<std::size_t>(pm_z), -1);
    for (int pz = 0; pz < pm_z; ++pz)
        for (int py = 0; py < pm_y; ++py) {
            const int sy = source_of(py, n_, m_), sz = d_ == 3 ? source_of(pz, n_, m_) : 0;
            if (sy < 0 || sz < 0) continue;
            row_source_[static_cast<std::size_t>(pz) * pm_y + py] = static_cast<long>(sz) * ny + sy;
        }
}

int PeriodicGrid::owner(const std::vector<int>& first, const std::vector<int>& rows,
                        int row) const {
    for (std::size_t q = 0; q < first.size(); ++q)
        if (row >= first[q] && row < first[q] + rows[q]) return static_cast<int>(q);
    return -1;
}

double PeriodicGrid::k_max() const {
    return std::numbers::pi * n_ / L_;
}

// The symbol of the corner-to-cell difference: with f at the cells' corners (offset h/2 on every
// axis), (D_a f)(x) = (1/(2^(d-1) h)) sum over the 2^d corners of +-f, whose symbol is
// i (2/h) sin(k_a h/2) prod_(m != a) cos(k_m h/2), second-order accurate in h.
void PeriodicGrid::use_compact_derivatives() {
    const double h = spacing();
    for (std::size_t s = 0; s < k2_.size(); ++s)
        for (int a = 0; a < d_; ++a) {
            double symbol = (2.0 / h) * std::sin(0.5 * h * k_[static_cast<std::size_t>(a)][s]);
            for (int m = 0; m < d_; ++m)
                if (m != a) symbol *= std::cos(0.5 * h * k_[static_cast<std::size_t>(m)][s]);
            dk_[static_cast<std::size_t>(a)][s] = symbol;
        }
}

void PeriodicGrid::derivative(const SpectralField& f, int axis, SpectralField& out) const {
    out.resize(f.size());
    const auto& ka = dk_[static_cast<std::size_t>(axis)];
    for (std::size_t s = 0; s < f.size(); ++s)
        out[s] = nyquist_[s] ? std::complex<double>(0.0) : std::complex<double>(0.0, ka[s]) * f[s];
}

void PeriodicGrid::to_padded(const SpectralField& f, RealField& out) const {
    to_padded(f.data(), out);
}

void PeriodicGrid::to_padded(const std::complex<double>* f, RealField& out, int axis) const {
    if (communicator().distributed()) {
        to_padded_distributed(f, out, axis);
        return;
    }
    // Same function on the finer grid: coefficients scale with the number of points, (m/n)^d,
    // and the inverse transform's 1/m^d is folded in here, so the factor is 1/n^d. Row by row
    // (rows are contiguous x runs): each padded coefficient is written once, data or zero.
    const double scale = 1.0 / std::pow(static_cast<double>(n_), d_);
    const std::size_t hx = static_cast<std::size_t>(n_ / 2 + 1),
                      hm = static_cast<std::size_t>(m_ / 2 + 1);
    const std::size_t nx = static_cast<std::size_t>(n_ / 2); // x = n/2 is Nyquist: zero
    const std::vector<double>* ka = axis < 0 ? nullptr : &dk_[static_cast<std::size_t>(axis)];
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
    if (communicator().distributed()) {
        from_padded_distributed(f, out);
        return;
    }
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

// The distributed padded products. A plane is one value of the slowest index (y in 2D, z in
// 3D); the modes both grids resolve (every signed index below n/2 in magnitude, x < n/2) go
// from the n-grid plane's owner to the padded plane's owner and back, each plane's values in
// the same order on both sides (rows by increasing index, x fastest), planes by increasing
// index within each sending rank.

PeriodicGrid::Exchange PeriodicGrid::plan_exchange(const std::vector<int>& first,
                                                   const std::vector<int>& rows,
                                                   std::vector<int> destination) const {
    const auto& comm = communicator();
    const auto P = static_cast<std::size_t>(comm.size());
    const int me = comm.rank();
    const auto per_plane =
        static_cast<int>(2 * static_cast<std::size_t>(n_ / 2) * (d_ == 3 ? n_ - 1 : 1));
    Exchange e;
    e.destination = std::move(destination);
    e.send.assign(P, 0);
    e.recv.assign(P, 0);
    for (std::size_t q = 0; q < P; ++q)
        for (int r = first[q]; r < first[q] + rows[q]; ++r) {
            const int to = e.destination[static_cast<std::size_t>(r)];
            if (to < 0) continue;
            if (static_cast<int>(q) == me) e.send[static_cast<std::size_t>(to)] += per_plane;
            if (to == me) e.recv[q] += per_plane;
        }
    e.offset.assign(P, 0);
    for (std::size_t q = 1; q < P; ++q)
        e.offset[q] = e.offset[q - 1] + static_cast<std::size_t>(e.send[q - 1]);
    e.sent = e.offset[P - 1] + static_cast<std::size_t>(e.send[P - 1]);
    for (int c : e.recv) e.received += static_cast<std::size_t>(c);
    return e;
}

void PeriodicGrid::plan_exchanges() {
    // Every n-grid plane with resolved modes goes to the owner of its padded plane (up), and
    // every padded plane that holds them back to the owner of its n-grid plane (down).
    std::vector<int> up(static_cast<std::size_t>(n_), -1), down(static_cast<std::size_t>(m_), -1);
    for (int z = 0; z < n_; ++z) {
        const int pz = padded_of(z, n_, m_);
        if (pz < 0) continue;
        up[static_cast<std::size_t>(z)] = owner(slabs_.pfirst, slabs_.prows, pz);
        down[static_cast<std::size_t>(pz)] = owner(slabs_.first, slabs_.rows, z);
    }
    up_ = plan_exchange(slabs_.first, slabs_.rows, std::move(up));
    down_ = plan_exchange(slabs_.pfirst, slabs_.prows, std::move(down));
}

PeriodicGrid::SlabLayout PeriodicGrid::slab_layout() const {
    const auto& comm = communicator();
    return {static_cast<std::size_t>(comm.size()),
            static_cast<std::size_t>(comm.rank()),
            static_cast<std::size_t>(n_ / 2 + 1),
            static_cast<std::size_t>(m_ / 2 + 1),
            static_cast<std::size_t>(n_ / 2),
            d_ == 3 ? n_ : 1,
            d_ == 3 ? m_ : 1};
}

void PeriodicGrid::to_padded_distributed(const std::complex<double>* f, RealField& out,
                                         int axis) const {
    const auto& comm = communicator();
    const auto [P, me, hx, hm, half, inner, pinner] = slab_layout();
    const double scale = 1.0 / std::pow(static_cast<double>(n_), d_);
    const std::vector<double>* ka = axis < 0 ? nullptr : &dk_[static_cast<std::size_t>(axis)];
    // Pack: my n-grid planes, each to the padded owner of its plane.
    send_.resize(up_.sent);
    auto offset = up_.offset;
    const int z0 = slabs_.first[me];
    for (int zl = 0; zl < slabs_.rows[me]; ++zl) {
        const int to = up_.destination[static_cast<std::size_t>(z0 + zl)];
        if (to < 0) continue;
        double* dst = send_.data() + offset[static_cast<std::size_t>(to)];
        for (int y = 0; y < inner; ++y) {
            if (d_ == 3 && padded_of(y, n_, m_) < 0) continue;
            const std::size_t s0 = (static_cast<std::size_t>(zl) * inner + y) * hx;
            for (std::size_t x = 0; x < half; ++x) {
                std::complex<double> v = scale * f[s0 + x];
                if (ka) v = std::complex<double>(0.0, (*ka)[s0 + x]) * v;
                *dst++ = v.real();
                *dst++ = v.imag();
            }
        }
        offset[static_cast<std::size_t>(to)] = static_cast<std::size_t>(dst - send_.data());
    }
    recv_.resize(up_.received);
    comm.exchange(send_.data(), up_.send, recv_.data(), up_.recv);
    // Unpack into the zeroed padded slab, senders in rank order.
    std::fill(pad_a_.begin(), pad_a_.end(), std::complex<double>(0.0));
    const int pz0 = slabs_.pfirst[me];
    const double* src = recv_.data();
    for (std::size_t q = 0; q < P; ++q)
        for (int z = slabs_.first[q]; z < slabs_.first[q] + slabs_.rows[q]; ++z) {
            if (up_.destination[static_cast<std::size_t>(z)] != static_cast<int>(me)) continue;
            const int pz = padded_of(z, n_, m_);
            for (int y = 0; y < inner; ++y) {
                const int py = d_ == 3 ? padded_of(y, n_, m_) : 0;
                if (py < 0) continue;
                std::complex<double>* row =
                    pad_a_.data() + (static_cast<std::size_t>(pz - pz0) * pinner + py) * hm;
                for (std::size_t x = 0; x < half; ++x, src += 2) row[x] = {src[0], src[1]};
            }
        }
    padded_->backward_unnormalised_destroying(pad_a_, out);
}

void PeriodicGrid::from_padded_distributed(const RealField& f, std::complex<double>* out) const {
    padded_->forward(f, pad_b_);
    const auto& comm = communicator();
    const auto [P, me, hx, hm, half, inner, pinner] = slab_layout();
    const double scale = std::pow(static_cast<double>(n_) / m_, d_);
    // Pack: my padded planes that hold resolved modes, each to the n-grid owner of its plane.
    send_.resize(down_.sent);
    auto offset = down_.offset;
    const int pz0 = slabs_.pfirst[me];
    for (int pl = 0; pl < slabs_.prows[me]; ++pl) {
        const int to = down_.destination[static_cast<std::size_t>(pz0 + pl)];
        if (to < 0) continue;
        double* dst = send_.data() + offset[static_cast<std::size_t>(to)];
        for (int y = 0; y < inner; ++y) {
            const int py = d_ == 3 ? padded_of(y, n_, m_) : 0;
            if (py < 0) continue;
            const std::complex<double>* row =
                pad_b_.data() + (static_cast<std::size_t>(pl) * pinner + py) * hm;
            for (std::size_t x = 0; x < half; ++x) {
                const std::complex<double> v = scale * row[x];
                *dst++ = v.real();
                *dst++ = v.imag();
            }
        }
        offset[static_cast<std::size_t>(to)] = static_cast<std::size_t>(dst - send_.data());
    }
    recv_.resize(down_.received);
    comm.exchange(send_.data(), down_.send, recv_.data(), down_.recv);
    std::fill(out, out + fft_.spectral_size(), std::complex<double>(0.0));
    const int z0 = slabs_.first[me];
    const double* src = recv_.data();
    for (std::size_t q = 0; q < P; ++q)
        for (int pz = slabs_.pfirst[q]; pz < slabs_.pfirst[q] + slabs_.prows[q]; ++pz) {
            if (down_.destination[static_cast<std::size_t>(pz)] != static_cast<int>(me)) continue;
            const int z = source_of(pz, n_, m_);
            for (int y = 0; y < inner; ++y) {
                if (d_ == 3 && padded_of(y, n_, m_) < 0) continue;
                std::complex<double>* row =
                    out + (static_cast<std::size_t>(z - z0) * inner + y) * hx;
                for (std::size_t x = 0; x < half; ++x, src += 2) row[x] = {src[0], src[1]};
            }
        }
}

} // namespace granflow::spectral
