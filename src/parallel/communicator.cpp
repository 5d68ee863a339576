#include "granflow/parallel/communicator.hpp"

#ifdef GRANFLOW_HAVE_MPI
#include <mpi.h>
#endif

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <stdexcept>

namespace granflow::parallel {

namespace {
Communicator* world_instance = nullptr;

#ifdef GRANFLOW_HAVE_MPI
MPI_Comm world_comm = MPI_COMM_WORLD;
MPI_Comm comm_of(const void* handle) {
    return *static_cast<const MPI_Comm*>(handle);
}
std::vector<int> displacements(const std::vector<int>& counts) {
    std::vector<int> d(counts.size(), 0);
    std::partial_sum(counts.begin(), counts.end() - 1, d.begin() + 1);
    return d;
}
// An MPI launcher's environment (Open MPI, MPICH and Slurm's PMI).
bool started_by_launcher() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
        if (std::getenv(v)) return true;
    return false;
}
#endif

} // namespace

const Communicator& Communicator::single() {
    static const Communicator one;
    return one;
}

const Communicator& Communicator::world() {
    return world_instance ? *world_instance : single();
}

Session::Session(int& argc, char**& argv) {
#ifdef GRANFLOW_HAVE_MPI
    if (!started_by_launcher()) return;
    MPI_Init(&argc, &argv);
    initialised_ = true;
    static Communicator w;
    MPI_Comm_rank(MPI_COMM_WORLD, &w.rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &w.size_);
    w.handle_ = w.size_ > 1 ? &world_comm : nullptr;
    world_instance = &w;
#else
    (void)argc;
    (void)argv;
#endif
}

Session::~Session() {
#ifdef GRANFLOW_HAVE_MPI
    if (initialised_) MPI_Finalize();
#endif
}

bool Session::launched_without_mpi(std::string& message) {
#ifdef GRANFLOW_HAVE_MPI
    (void)message;
    return false;
#else
    const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
    if (!size) size = std::getenv("PMI_SIZE");
    if (!size || std::atoi(size) <= 1) return false;
    const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
    if (!rank) rank = std::getenv("PMI_RANK");
    message = rank && std::atoi(rank) != 0
                  ? std::string()
                  : std::string("started by mpirun on ") + size +
                        " processes, but this granflow was built without MPI (install Open MPI "
                        "and libfftw3-mpi, scripts/install-deps.sh, and rebuild): run it without "
                        "mpirun";
    return true;
#endif
}

void Communicator::sum(double* values, std::size_t n) const {
    if (!distributed()) return;
#ifdef GRANFLOW_HAVE_MPI
    MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(n), MPI_DOUBLE, MPI_SUM, comm_of(handle_));
#else
    (void)values;
    (void)n;
#endif
}

double Communicator::sum(double value) const {
    sum(&value, 1);
    return value;
}

double Communicator::max(double value) const {
#ifdef GRANFLOW_HAVE_MPI
    if (distributed())
        MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_DOUBLE, MPI_MAX, comm_of(handle_));
#endif
    return value;
}

int Communicator::max(int value) const {
#ifdef GRANFLOW_HAVE_MPI
    if (distributed()) MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_INT, MPI_MAX, comm_of(handle_));
#endif
    return value;
}

void Communicator::broadcast(double* values, std::size_t n) const {
#ifdef GRANFLOW_HAVE_MPI
    if (distributed()) MPI_Bcast(values, static_cast<int>(n), MPI_DOUBLE, 0, comm_of(handle_));
#else
    (void)values;
    (void)n;
#endif
}

double Communicator::broadcast(double value) const {
    broadcast(&value, 1);
    return value;
}

void Communicator::exchange(const double* send, const std::vector<int>& send_counts, double* recv,
                            [[maybe_unused]] const std::vector<int>& recv_counts) const {
    if (!distributed()) {
        std::copy(send, send + send_counts.at(0), recv);
        return;
    }
#ifdef GRANFLOW_HAVE_MPI
    const auto sd = displacements(send_counts), rd = displacements(recv_counts);
    MPI_Alltoallv(send, send_counts.data(), sd.data(), MPI_DOUBLE, recv, recv_counts.data(),
                  rd.data(), MPI_DOUBLE, comm_of(handle_));
#endif
}

void Communicator::gather(const double* send, const std::vector<int>& counts, double* recv) const {
    if (!distributed()) {
        std::copy(send, send + counts.at(0), recv);
        return;
    }
#ifdef GRANFLOW_HAVE_MPI
    const auto d = displacements(counts);
    MPI_Gatherv(send, counts[static_cast<std::size_t>(rank_)], MPI_DOUBLE, recv, counts.data(),
                d.data(), MPI_DOUBLE, 0, comm_of(handle_));
#endif
}

void Communicator::scatter(const double* send, const std::vector<int>& counts, double* recv) const {
    if (!distributed()) {
        std::copy(send, send + counts.at(0), recv);
        return;
    }
#ifdef GRANFLOW_HAVE_MPI
    const auto d = displacements(counts);
    MPI_Scatterv(send, counts.data(), d.data(), MPI_DOUBLE, recv,
                 counts[static_cast<std::size_t>(rank_)], MPI_DOUBLE, 0, comm_of(handle_));
#endif
}

} // namespace granflow::parallel
