#include "granflow/spectral/fft.hpp"

#include <fftw3.h>
#ifdef GRANFLOW_HAVE_MPI
#include <fftw3-mpi.h>
#endif

#include <algorithm>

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
    // Distributed transforms work in FFTW's own slab buffers: real rows padded to
    // 2 (nx/2 + 1) doubles, the complex slab as it is.
    bool distributed = false;
    double* real = nullptr;
    fftw_complex* complex = nullptr;
    std::size_t rows = 0, nx = 0, padded_nx = 0; // real rows of this rank, their lengths
};

RealFft::RealFft(std::vector<int> shape, int threads, bool measure,
                 const parallel::Communicator& comm)
    : shape_(std::move(shape)), comm_(&comm), plans_(std::make_unique<Plans>()) {
    if (shape_.size() != 2 && shape_.size() != 3)
        throw std::invalid_argument("RealFft: 2 or 3 dimensions");
    global_real_size_ = 1;
    for (int n : shape_) {
        if (n < 2 || n % 2)
            throw std::invalid_argument("RealFft: sizes must be even, got " + std::to_string(n));
        global_real_size_ *= static_cast<std::size_t>(n);
    }
    // FFTW wants the slowest dimension first.
    std::vector<int> dims(shape_.rbegin(), shape_.rend());
    const unsigned flags = (measure ? FFTW_MEASURE : FFTW_ESTIMATE);
    std::lock_guard<std::mutex> lock(planner_mutex());
    ensure_threads();
    fftw_plan_with_nthreads(std::max(1, threads));
    if (comm.distributed()) {
        make_distributed(dims, flags);
        return;
    }
    real_size_ = global_real_size_;
    local_rows_ = dims[0];
    spectral_size_ = real_size_ / static_cast<std::size_t>(shape_[0]) *
                     static_cast<std::size_t>(shape_[0] / 2 + 1);
    RealField r(real_size_);
    SpectralField c(spectral_size_);
    scratch_.resize(spectral_size_);
    auto* cp = reinterpret_cast<fftw_complex*>(c.data());
    plans_->forward =
        fftw_plan_dft_r2c(static_cast<int>(dims.size()), dims.data(), r.data(), cp, flags);
    plans_->backward =
        fftw_plan_dft_c2r(static_cast<int>(dims.size()), dims.data(), cp, r.data(), flags);
    if (!plans_->forward || !plans_->backward)
        throw std::runtime_error("FFTW could not make a plan");
}

void RealFft::make_distributed(const std::vector<int>& dims, unsigned flags) {
#ifdef GRANFLOW_HAVE_MPI
    static const bool mpi_ready = (fftw_mpi_init(), true);
    (void)mpi_ready;
    const MPI_Comm comm = *static_cast<const MPI_Comm*>(comm_->native_handle());
    std::vector<ptrdiff_t> n(dims.begin(), dims.end()), nc = n;
    nc.back() = n.back() / 2 + 1;
    ptrdiff_t local_n0 = 0, start0 = 0;
    const ptrdiff_t alloc =
        fftw_mpi_local_size(static_cast<int>(n.size()), nc.data(), comm, &local_n0, &start0);
    first_row_ = static_cast<int>(start0);
    local_rows_ = static_cast<int>(local_n0);
    auto& p = *plans_;
    p.distributed = true;
    p.nx = static_cast<std::size_t>(n.back());
    p.padded_nx = 2 * static_cast<std::size_t>(nc.back());
    p.rows = static_cast<std::size_t>(local_n0);
    for (std::size_t k = 1; k + 1 < n.size(); ++k) p.rows *= static_cast<std::size_t>(n[k]);
    real_size_ = p.rows * p.nx;
    spectral_size_ = p.rows * static_cast<std::size_t>(nc.back());
    p.complex = fftw_alloc_complex(static_cast<std::size_t>(std::max<ptrdiff_t>(alloc, 1)));
    p.real = fftw_alloc_real(2 * static_cast<std::size_t>(std::max<ptrdiff_t>(alloc, 1)));
    if (!p.complex || !p.real) throw std::bad_alloc();
    p.forward =
        fftw_mpi_plan_dft_r2c(static_cast<int>(n.size()), n.data(), p.real, p.complex, comm, flags);
    p.backward =
        fftw_mpi_plan_dft_c2r(static_cast<int>(n.size()), n.data(), p.complex, p.real, comm, flags);
    if (!p.forward || !p.backward) throw std::runtime_error("FFTW could not make an MPI plan");
#else
    (void)dims;
    (void)flags;
    throw std::runtime_error("RealFft: this build has no MPI");
#endif
}

RealFft::~RealFft() {
    std::lock_guard<std::mutex> lock(planner_mutex());
    if (plans_->forward) fftw_destroy_plan(plans_->forward);
    if (plans_->backward) fftw_destroy_plan(plans_->backward);
    if (plans_->real) fftw_free(plans_->real);
    if (plans_->complex) fftw_free(plans_->complex);
}

void RealFft::forward(const RealField& in, SpectralField& out) const {
    out.resize(spectral_size_);
    const auto& p = *plans_;
    if (p.distributed) {
        for (std::size_t r = 0; r < p.rows; ++r)
            std::copy_n(in.data() + r * p.nx, p.nx, p.real + r * p.padded_nx);
        fftw_execute(p.forward);
        std::copy_n(reinterpret_cast<const std::complex<double>*>(p.complex), spectral_size_,
                    out.data());
        return;
    }
    // r2c leaves its input intact for out-of-place transforms; FFTW's signature is not const.
    fftw_execute_dft_r2c(p.forward, const_cast<double*>(in.data()),
                         reinterpret_cast<fftw_complex*>(out.data()));
}

void RealFft::backward(const SpectralField& in, RealField& out) const {
    if (plans_->distributed) {
        // FFTW's own buffer takes the input: no scratch copy.
        backward_distributed(in.data(), out);
    } else {
        out.resize(real_size_);
        scratch_ = in;
        fftw_execute_dft_c2r(plans_->backward, reinterpret_cast<fftw_complex*>(scratch_.data()),
                             out.data());
    }
    const double norm = 1.0 / static_cast<double>(global_real_size_);
    for (double& x : out) x *= norm;
}

void RealFft::backward_distributed(const std::complex<double>* in, RealField& out) const {
    out.resize(real_size_);
    const auto& p = *plans_;
    std::copy_n(in, spectral_size_, reinterpret_cast<std::complex<double>*>(p.complex));
    fftw_execute(p.backward);
    for (std::size_t r = 0; r < p.rows; ++r)
        std::copy_n(p.real + r * p.padded_nx, p.nx, out.data() + r * p.nx);
}

void RealFft::backward_unnormalised_destroying(SpectralField& in, RealField& out) const {
    if (plans_->distributed) {
        backward_distributed(in.data(), out);
        return;
    }
    out.resize(real_size_);
    fftw_execute_dft_c2r(plans_->backward, reinterpret_cast<fftw_complex*>(in.data()), out.data());
}

} // namespace granflow::spectral
