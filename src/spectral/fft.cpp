#include "granflow/spectral/fft.hpp"

#include <fftw3.h>

#include <mutex>
#include <new>
#include <stdexcept>
#include <string>

namespace granflow::spectral {

template <class T>
T* AlignedAllocator<T>::allocate(std::size_t n) {
    void* p = fftw_malloc(n * sizeof(T));
    if (!p && n) throw std::bad_alloc();
    return static_cast<T*>(p);
}

template <class T>
void AlignedAllocator<T>::deallocate(T* p, std::size_t) noexcept {
    fftw_free(p);
}

template struct AlignedAllocator<double>;
template struct AlignedAllocator<std::complex<double>>;

namespace {
// FFTW's planner is not thread-safe, and threads are initialised once per process.
std::mutex& planner_mutex() {
    static std::mutex m;
    return m;
}
void ensure_threads() {
    static const bool ok = fftw_init_threads() != 0;
    if (!ok) throw std::runtime_error("FFTW threads could not be initialised");
}
} // namespace

struct RealFft::Plans {
    fftw_plan forward = nullptr, backward = nullptr;
};

RealFft::RealFft(std::vector<int> shape, int threads, bool measure)
    : shape_(std::move(shape)), plans_(std::make_unique<Plans>()) {
    if (shape_.size() != 2 && shape_.size() != 3)
        throw std::invalid_argument("RealFft: 2 or 3 dimensions");
    real_size_ = 1;
    for (int n : shape_) {
        if (n < 2 || n % 2)
            throw std::invalid_argument("RealFft: sizes must be even, got " + std::to_string(n));
        real_size_ *= static_cast<std::size_t>(n);
    }
    spectral_size_ = real_size_ / static_cast<std::size_t>(shape_[0]) *
                     static_cast<std::size_t>(shape_[0] / 2 + 1);
    // FFTW wants the slowest dimension first.
    std::vector<int> dims(shape_.rbegin(), shape_.rend());
    RealField r(real_size_);
    SpectralField c(spectral_size_);
    scratch_.resize(spectral_size_);
    const unsigned flags = (measure ? FFTW_MEASURE : FFTW_ESTIMATE);
    std::lock_guard<std::mutex> lock(planner_mutex());
    ensure_threads();
    fftw_plan_with_nthreads(std::max(1, threads));
    auto* cp = reinterpret_cast<fftw_complex*>(c.data());
    plans_->forward =
        fftw_plan_dft_r2c(static_cast<int>(dims.size()), dims.data(), r.data(), cp, flags);
    plans_->backward =
        fftw_plan_dft_c2r(static_cast<int>(dims.size()), dims.data(), cp, r.data(), flags);
    if (!plans_->forward || !plans_->backward)
        throw std::runtime_error("FFTW could not make a plan");
}

RealFft::~RealFft() {
    std::lock_guard<std::mutex> lock(planner_mutex());
    if (plans_->forward) fftw_destroy_plan(plans_->forward);
    if (plans_->backward) fftw_destroy_plan(plans_->backward);
}

void RealFft::forward(const RealField& in, SpectralField& out) const {
    out.resize(spectral_size_);
    // r2c leaves its input intact for out-of-place transforms; FFTW's signature is not const.
    fftw_execute_dft_r2c(plans_->forward, const_cast<double*>(in.data()),
                         reinterpret_cast<fftw_complex*>(out.data()));
}

void RealFft::backward(const SpectralField& in, RealField& out) const {
    out.resize(real_size_);
    scratch_ = in;
    fftw_execute_dft_c2r(plans_->backward, reinterpret_cast<fftw_complex*>(scratch_.data()),
                         out.data());
    const double norm = 1.0 / static_cast<double>(real_size_);
    for (double& x : out) x *= norm;
}

void RealFft::backward_unnormalised_destroying(SpectralField& in, RealField& out) const {
    out.resize(real_size_);
    fftw_execute_dft_c2r(plans_->backward, reinterpret_cast<fftw_complex*>(in.data()), out.data());
}

} // namespace granflow::spectral
