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
find_package(toml11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_library(FFTW3_THREADS_LIBRARY NAMES fftw3_threads REQUIRED)
find_package(SUNDIALS REQUIRED CONFIG)
find_package(GTest REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX) # GCC's libgomp: threads the continuum's pointwise terms
find_package(benchmark QUIET)

# Core: scenes, I/O, physics functions shared by every module.
add_library(granflow_core STATIC
  src/scene.cpp
  src/system_config.cpp
  src/output.cpp
  src/progress.cpp
  src/interrupt.cpp
  src/linear_theory.cpp
  src/spectral/fft.cpp
  src/spectral/grid.cpp
  src/spectral/collocation.cpp
  src/analysis/structure_factors.cpp
  src/analysis/frame_analysis.cpp
  src/analysis/field_file.cpp
  src/analyze_command.cpp
  src/compare_command.cpp
  src/continuum/time_integrator.cpp
  src/continuum/stochastic_integrator.cpp
  src/continuum/hydrodynamics.cpp
  src/continuum/wall_hydrodynamics.cpp
  src/continuum/wall_run.cpp
  src/continuum/continuum_run.cpp
  src/dispersion_command.cpp
  src/io/hdf5.cpp)
target_include_directories(granflow_core PUBLIC include)
target_include_directories(granflow_core SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(granflow_core PUBLIC granflow_warnings granflow_optimise
                      PRIVATE toml11::toml11 ${HDF5_C_LIBRARIES} Eigen3::Eigen
                              ${FFTW3_THREADS_LIBRARY} PkgConfig::FFTW3
                              SUNDIALS::arkode SUNDIALS::nvecserial OpenMP::OpenMP_CXX
                              nlohmann_json::nlohmann_json)
target_compile_definitions(granflow_core PRIVATE GRANFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Event-driven particle engine.
add_library(granflow_particle STATIC
  particle/engine.cpp
  particle/initial_state.cpp
  particle/observables.cpp
  particle/particle_run.cpp)
target_include_directories(granflow_particle PUBLIC particle)
target_link_libraries(granflow_particle PUBLIC granflow_core PRIVATE nlohmann_json::nlohmann_json)

add_executable(granflow src/main.cpp src/coupled_run.cpp src/ensemble_run.cpp
                        src/tradeoff_command.cpp src/child_run.cpp)
target_compile_definitions(granflow PRIVATE GRANFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(granflow PRIVATE granflow_particle CLI11::CLI11 nlohmann_json::nlohmann_json)

enable_testing()
add_subdirectory(tests)
