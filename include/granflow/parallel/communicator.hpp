#pragma once
// The ranks a run is spread over: MPI's world when the program was started by mpirun (and
// granflow was built with MPI), one rank otherwise. The only user of mpi.h is this header's
// implementation (src/parallel/communicator.cpp); the FFTW and SUNDIALS adapters take the MPI
// communicator from native_handle().
//
// Every call here is collective: all ranks make it, in the same order. With one rank they
// return their input and communicate nothing, so a serial run is exactly a run without MPI.

#include <cstddef>
#include <exception>
#include <string>
#include <vector>

namespace granflow::parallel {

class Communicator {
  public:
    // The world of this process: MPI_COMM_WORLD after init() under mpirun, else one rank.
    static const Communicator& world();
    // One rank, whatever the process was started by.
    static const Communicator& single();

    int rank() const { return rank_; }
    int size() const { return size_; }
    bool distributed() const { return size_ > 1; }
    bool root() const { return rank_ == 0; }

    // Sums and maxima over the ranks, element by element, in place.
    void sum(double* values, std::size_t n) const;
    double sum(double value) const;
    double max(double value) const;
    int max(int value) const;
    // Rank 0's values on every rank.
    void broadcast(double* values, std::size_t n) const;
    double broadcast(double value) const;
    // Each rank sends send_counts[r] doubles to rank r (consecutive in send) and receives
    // recv_counts[r] from rank r (consecutive in recv, by rank).
    void exchange(const double* send, const std::vector<int>& send_counts, double* recv,
                  const std::vector<int>& recv_counts) const;
    // Rank r's count doubles concatenated in rank order on rank 0 (counts: every rank's), and
    // the reverse: rank 0's concatenation split out to the ranks.
    void gather(const double* send, const std::vector<int>& counts, double* recv) const;
    void scatter(const double* send, const std::vector<int>& counts, double* recv) const;

    // MPI_Comm* (nullptr with one rank), for the adapters of MPI-aware libraries.
    const void* native_handle() const { return handle_; }

  private:
    Communicator() = default;
    int rank_ = 0, size_ = 1;
    const void* handle_ = nullptr;
    friend class Session;
};

// MPI for the lifetime of main(): initialised only when the process was started by an MPI
// launcher (its environment says so) and granflow was built with MPI; finalised at the end.
class Session {
  public:
    Session(int& argc, char**& argv);
    ~Session();
    Session(const Session&) = delete;
    Session& operator=(const Session&) = delete;
    // Started by an MPI launcher as one of several processes, but built without MPI: every
    // process would run the whole scene into the same output. The message to print (on the
    // launcher's rank 0 only, empty elsewhere) when so, nothing otherwise.
    static bool launched_without_mpi(std::string& message);

  private:
    bool initialised_ = false;
};

// A failure rank 0 reports: the other ranks stop with this, silently, and the same exit code.
struct SilentError : std::exception {
    explicit SilentError(int exit_code = 1) : code(exit_code) {}
    const char* what() const noexcept override { return "stopped with rank 0"; }
    int code;
};

} // namespace granflow::parallel
