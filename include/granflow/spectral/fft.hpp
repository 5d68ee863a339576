#pragma once
// Real-to-complex FFTs on a periodic grid: the only users of FFTW are this header's
// implementation (src/spectral/fft.cpp). Plans are made once per shape and reused; fields live
// in FFTW-aligned storage so the new-array execute interface applies.
//
// Layout: real fields are [ny][nx] (2D) or [nz][ny][nx] (3D), x fastest; spectral fields are
// the same with the fastest index halved, nx/2 + 1 complex values. On several ranks
// (parallel/communicator.hpp) each holds a slab of the slowest index, rows [first_row,
// first_row + local_rows), in both spaces (FFTW's MPI transforms, output not transposed); the
// sizes below are then the rank's own, and the transforms are collective.

#include "granflow/parallel/communicator.hpp"

#include <array>
#include <complex>
#include <cstddef>
#include <memory>
#include <vector>

namespace granflow::spectral {

// Allocator handing out FFTW-aligned memory (SIMD alignment for the new-array interface).
template <class T>
struct AlignedAllocator {
    using value_type = T;
    AlignedAllocator() = default;
    template <class U>
    AlignedAllocator(const AlignedAllocator<U>&) {}
    T* allocate(std::size_t n);
    void deallocate(T* p, std::size_t) noexcept;
    template <class U>
    bool operator==(const AlignedAllocator<U>&) const {
        return true;
    }
};

using RealField = std::vector<double, AlignedAllocator<double>>;
using SpectralField = std::vector<std::complex<double>, AlignedAllocator<std::complex<double>>>;

class RealFft {
  public:
    // shape = {nx, ny} or {nx, ny, nz} (x fastest); all even. threads > 1 uses FFTW's threads.
    // measure = true asks FFTW to time candidate algorithms (slower planning, faster runs).
    RealFft(std::vector<int> shape, int threads = 1, bool measure = false,
            const parallel::Communicator& comm = parallel::Communicator::single());
    ~RealFft();
    RealFft(const RealFft&) = delete;
    RealFft& operator=(const RealFft&) = delete;

    std::size_t real_size() const { return real_size_; }
    std::size_t spectral_size() const { return spectral_size_; }
    const std::vector<int>& shape() const { return shape_; }
    // The whole grid's point count, and this rank's slab of the slowest index.
    std::size_t global_real_size() const { return global_real_size_; }
    int first_row() const { return first_row_; }
    int local_rows() const { return local_rows_; }
    const parallel::Communicator& communicator() const { return *comm_; }

    // Unnormalised forward transform; `in` is left unchanged.
    void forward(const RealField& in, SpectralField& out) const;
    // Inverse, normalised by 1/N so that backward(forward(f)) = f; `in` is left unchanged.
    void backward(const SpectralField& in, RealField& out) const;
    // The inverse without the 1/N and without copying: `in` is overwritten (FFTW's c2r works in
    // it). For callers that rebuild their input every time and fold 1/N into it.
    void backward_unnormalised_destroying(SpectralField& in, RealField& out) const;

  private:
    void make_distributed(const std::vector<int>& dims, unsigned flags);
    // c2r of a distributed slab through FFTW's buffers (in is left unchanged).
    void backward_distributed(const std::complex<double>* in, RealField& out) const;
    std::vector<int> shape_;
    std::size_t real_size_, spectral_size_, global_real_size_;
    int first_row_ = 0, local_rows_ = 0;
    const parallel::Communicator* comm_;
    struct Plans;
    std::unique_ptr<Plans> plans_;
    mutable SpectralField scratch_; // c2r destroys its input
};

} // namespace granflow::spectral
