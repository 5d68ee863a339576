cmake_minimum_required(VERSION 3.20)
project(granflow VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GRANFLOW_WERROR "Treat warnings as errors" OFF)
option(GRANFLOW_NATIVE "Optimise for the build machine's CPU" ON)

add_library(granflow_warnings INTERFACE)
target_compile_options(granflow_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
                       $<$<BOOL:${GRANFLOW_WERROR}>:-Werror>)
add_library(granflow_optimise INTERFACE)
if(GRANFLOW_NATIVE)
  target_compile_options(granflow_optimise INTERFACE -march=native)
endif()
# sqrt and friends never set errno here, which lets the compiler vectorise and inline them.
target_compile_options(granflow_optimise INTERFACE -fno-math-errno)

set(HDF5_PREFER_PARALLEL FALSE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_library(FFTW3_THREADS_LIBRARY NAMES fftw3_threads REQUIRED)
find_package(SUNDIALS REQUIRED CONFIG)
find_package(GTest REQUIRED)

# MPI (optional): periodic continuum runs on several ranks (mpirun), with FFTW's MPI transforms
# and SUNDIALS' parallel vectors. On by default where Open MPI, libfftw3-mpi and the parallel
# vectors are installed (scripts/install-deps.sh installs them); without them, or with
# -DGRANFLOW_MPI=OFF, the program is the same on one rank.
option(GRANFLOW_MPI "Build with MPI where it is installed" ON)
set(GRANFLOW_HAVE_MPI OFF)
if(GRANFLOW_MPI)
  find_package(MPI QUIET COMPONENTS CXX)
  find_library(FFTW3_MPI_LIBRARY NAMES fftw3_mpi)
  if(MPI_CXX_FOUND AND FFTW3_MPI_LIBRARY AND TARGET SUNDIALS::nvecparallel)
    set(GRANFLOW_HAVE_MPI ON)
  endif()
endif()
message(STATUS "granflow: MPI ${GRANFLOW_HAVE_MPI}")
find_package(benchmark QUIET)

# One library per module (ARCHITECTURE.md); each foreign library is linked by the one module
# whose adapter uses it.

# io: scenes (toml++, header-only inside src/scene.cpp), the HDF5 layer, outputs written then renamed, progress, signals.
add_library(granflow_io STATIC
  src/scene.cpp
  src/system_config.cpp
  src/output.cpp
  src/progress.cpp
  src/interrupt.cpp
  src/io/hdf5.cpp
  src/io/xdmf.cpp)
target_include_directories(granflow_io PUBLIC include)
target_include_directories(granflow_io SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(granflow_io PUBLIC granflow_warnings granflow_optimise
                      PRIVATE ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json)

# physics: kinetic theory and the gas model (header-only), the linear theory (Eigen).
add_library(granflow_physics STATIC src/linear_theory.cpp)
target_include_directories(granflow_physics PUBLIC include)
target_link_libraries(granflow_physics PUBLIC granflow_warnings granflow_optimise
                      PRIVATE Eigen3::Eigen)

# parallel: the ranks of a run (the only mpi.h user: src/parallel/communicator.cpp).
add_library(granflow_parallel STATIC src/parallel/communicator.cpp)
target_include_directories(granflow_parallel PUBLIC include)
target_link_libraries(granflow_parallel PUBLIC granflow_warnings granflow_optimise)
if(GRANFLOW_HAVE_MPI)
  target_compile_definitions(granflow_parallel PUBLIC GRANFLOW_HAVE_MPI)
  target_link_libraries(granflow_parallel PUBLIC MPI::MPI_CXX)
endif()

# spectral: the FFTW adapter (serial and MPI transforms), periodic grids, collocation axes.
add_library(granflow_spectral STATIC
  src/spectral/fft.cpp
  src/spectral/grid.cpp
  src/spectral/collocation.cpp)
target_include_directories(granflow_spectral PUBLIC include)
target_link_libraries(granflow_spectral PUBLIC granflow_parallel granflow_warnings
                      granflow_optimise
                      PRIVATE Eigen3::Eigen ${FFTW3_THREADS_LIBRARY} PkgConfig::FFTW3)
if(GRANFLOW_HAVE_MPI)
  target_link_libraries(granflow_spectral PRIVATE ${FFTW3_MPI_LIBRARY})
endif()

# analysis: structure factors, correlations, the field-file reader of both instruments.
add_library(granflow_analysis STATIC
  src/analysis/structure_factors.cpp
  src/analysis/frame_analysis.cpp
  src/analysis/field_file.cpp)
target_link_libraries(granflow_analysis PUBLIC granflow_spectral granflow_physics granflow_io
                      PRIVATE nlohmann_json::nlohmann_json)

# Fuzzing build (scripts/fuzz.sh, clang): the parsers and readers only, instrumented.
option(GRANFLOW_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang) and nothing else" OFF)
if(GRANFLOW_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(OpenMP REQUIRED COMPONENTS CXX) # GCC's libgomp: threads the continuum's pointwise terms

# continuum: the solvers, their integrators (the SUNDIALS adapter), configuration, initial
# fields and the run loop of both drivers.
add_library(granflow_continuum STATIC
  src/continuum/time_integrator.cpp
  src/continuum/stochastic_integrator.cpp
  src/continuum/hydrodynamics.cpp
  src/continuum/wall_hydrodynamics.cpp
  src/continuum/config.cpp
  src/continuum/initial_fields.cpp
  src/continuum/handover_filter.cpp
  src/continuum/run_loop.cpp
  src/continuum/wall_run.cpp
  src/continuum/continuum_run.cpp)
target_link_libraries(granflow_continuum
                      PUBLIC granflow_analysis granflow_spectral granflow_physics granflow_io
                      PRIVATE Eigen3::Eigen SUNDIALS::arkode SUNDIALS::nvecserial
                              OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
if(GRANFLOW_HAVE_MPI)
  target_link_libraries(granflow_continuum PRIVATE SUNDIALS::nvecparallel)
endif()

# particle: the event-driven engine and its runs.
add_library(granflow_particle STATIC
  particle/engine.cpp
  particle/initial_state.cpp
  particle/observables.cpp
  particle/particle_run.cpp
  particle/shear_mode.cpp
  particle/hcs_noise.cpp)
target_include_directories(granflow_particle PUBLIC particle)
target_link_libraries(granflow_particle PUBLIC granflow_physics granflow_io
                      PRIVATE nlohmann_json::nlohmann_json)

# commands: what the granflow program does besides running one scene (analyze, compare,
# dispersion, tradeoff, viscosity), coupled runs and ensembles; the only module that sees both
# instruments.
add_library(granflow_commands STATIC
  src/commands/analyze_command.cpp
  src/commands/compare_command.cpp
  src/commands/dispersion_command.cpp
  src/commands/viscosity_command.cpp
  src/commands/noise_command.cpp
  src/commands/coupled_run.cpp
  src/commands/ensemble_run.cpp
  src/commands/tradeoff_command.cpp
  src/commands/child_run.cpp)
target_include_directories(granflow_commands PUBLIC src/commands)
target_link_libraries(granflow_commands
                      PUBLIC granflow_continuum granflow_particle granflow_analysis
                      PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(granflow_commands PRIVATE GRANFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(granflow src/main.cpp)
target_link_libraries(granflow PRIVATE granflow_commands CLI11::CLI11)

enable_testing()
add_subdirectory(tests)
