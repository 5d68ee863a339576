#pragma once
// Real-to-complex FFTs on a periodic grid: the only users of FFTW are this header's
// implementation (src/spectral/fft.cpp). Plans are made once per shape and reused; fields live
// in FFTW-aligned storage so the new-array execute interface applies.
//
// Layout, chosen so that FFTW's MPI slab decomposition (over the slowest index) can follow
// without a rewrite: real fields are [ny][nx] (2D) or [nz][ny][nx] (3D), x fastest; spectral
// fields are the same with the fastest index halved, nx/2 + 1 complex values.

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
    RealFft(std::vector<int> shape, int threads = 1, bool measure = false);
    ~RealFft();
    RealFft(const RealFft&) = delete;
    RealFft& operator=(const RealFft&) = delete;

    std::size_t real_size() const { return real_size_; }
    std::size_t spectral_size() const { return spectral_size_; }
    const std::vector<int>& shape() const { return shape_; }

    // Unnormalised forward transform; `in` is left unchanged.
    void forward(const RealField& in, SpectralField& out) const;
    // Inverse, normalised by 1/N so that backward(forward(f)) = f; `in` is left unchanged.
    void backward(const SpectralField& in, RealField& out) const;
    // The inverse without the 1/N and without copying: `in` is overwritten (FFTW's c2r works in
    // it). For callers that rebuild their input every time and fold 1/N into it.
    void backward_unnormalised_destroying(SpectralField& in, RealField& out) const;

  private:
    std::vector<int> shape_;
    std::size_t real_size_, spectral_size_;
    struct Plans;
    std::unique_ptr<Plans> plans_;
    mutable SpectralField scratch_; // c2r destroys its input
};

} // namespace granflow::spectral
