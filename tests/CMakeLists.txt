include(GoogleTest)

# Fast unit tests (seconds).
add_executable(granflow_unit_tests
  core/test_scene.cpp
  core/test_progress.cpp
  core/test_hdf5.cpp
  core/test_kinetic_theory.cpp
  core/test_gas_model.cpp
  core/test_linear_theory.cpp
  core/test_spectral.cpp
  core/test_time_integrator.cpp
  core/test_structure_factors.cpp
  core/test_frame_analysis.cpp
  continuum/test_walls.cpp
  continuum/test_tc_model.cpp
  continuum/test_cluster_closure.cpp
  continuum/test_auto_grid.cpp
  continuum/test_random_fluxes.cpp
  continuum/test_handover_filter.cpp
  continuum/test_filter_energy.cpp
  particle/test_event_calendar.cpp
  particle/test_collision_rule.cpp
  particle/test_initial_state.cpp
  particle/test_observables.cpp
  particle/test_engine.cpp
  particle/test_huge_pages.cpp
  particle/test_hcs_noise.cpp
  cli/test_cli_particles.cpp
  cli/test_cli_continuum.cpp
  cli/test_cli_commands.cpp
  cli/test_cli_walls.cpp)
target_link_libraries(granflow_unit_tests PRIVATE granflow_commands GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_definitions(granflow_unit_tests PRIVATE
  GRANFLOW_EXE="$<TARGET_FILE:granflow>"
  GRANFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(granflow_unit_tests granflow)
gtest_discover_tests(granflow_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Physics validation (minutes): the engine against independent numbers.
add_executable(granflow_validation
  particle/validate_elastic.cpp
  particle/validate_cooling.cpp
  particle/validate_viscosity.cpp
  particle/validate_noise.cpp
  continuum/validate_linear_modes.cpp
  continuum/validate_fluctuations.cpp)
target_link_libraries(granflow_validation PRIVATE granflow_continuum granflow_particle GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_include_directories(granflow_validation PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(granflow_validation PRIVATE GRANFLOW_EXE="$<TARGET_FILE:granflow>"
  GRANFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(granflow_validation granflow)
gtest_discover_tests(granflow_validation PROPERTIES LABELS validation TIMEOUT 1200
                     DISCOVERY_TIMEOUT 60)

# The output layout read back with h5py (Debian's python3, not the first python3 on PATH).
add_test(NAME h5md_layout_python
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/check_particle_output.py
          $<TARGET_FILE:granflow> ${PROJECT_SOURCE_DIR}/cases/default.toml
          ${CMAKE_CURRENT_BINARY_DIR}/h5md_layout_out)
set_tests_properties(h5md_layout_python PROPERTIES LABELS unit)

# The outputs through the readers users have (tests/check_readers.py): meshio's XDMF time
# series and MDAnalysis' H5MD reader (installed by scripts/install-deps.sh), and ParaView's
# default XDMF reader through pvbatch, skipped with a message where ParaView is not installed.
add_test(NAME readers_meshio_mdanalysis
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/check_readers.py
          $<TARGET_FILE:granflow> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/readers_out)
set_tests_properties(readers_meshio_mdanalysis PROPERTIES LABELS unit)
add_test(NAME readers_paraview
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/check_readers.py
          $<TARGET_FILE:granflow> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/readers_pv_out
          --paraview)
set_tests_properties(readers_paraview PROPERTIES LABELS unit SKIP_RETURN_CODE 77)

# The stability envelope's corners, short versions: each finishes with its invariants or
# stops with its clear message (scripts/envelope.py --quick, about a minute).
add_test(NAME envelope_corners
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/envelope.py --quick
          --out ${CMAKE_CURRENT_BINARY_DIR}/envelope_out)
set_tests_properties(envelope_corners PROPERTIES LABELS validation TIMEOUT 600)

# The reference figures, quick version (scripts/reference_figures.py --quick: two coupled
# hcs_fig1 realisations to tau = 220, about a minute): every figure and report.md are made, and
# while the gas is homogeneous the particles follow the kinetic theory's HCS (E within 1 % of
# Haff to tau = 40, tau(t) within 1 % of the HCS law; measured 0.4 % and 0.3 %).
add_test(NAME reference_figures_quick
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/reference_figures.py --quick --check
          --granflow $<TARGET_FILE:granflow> --out ${CMAKE_CURRENT_BINARY_DIR}/reference_figures_out)
set_tests_properties(reference_figures_quick PROPERTIES LABELS validation TIMEOUT 600)

# Benchmarks are programs that print figures; they are built, never run as tests.
add_executable(particle_bench bench/particle_bench.cpp)
target_link_libraries(particle_bench PRIVATE granflow_particle)
add_executable(memory_bench bench/memory_bench.cpp)
add_executable(continuum_bench bench/continuum_bench.cpp)
target_link_libraries(continuum_bench PRIVATE granflow_continuum)

# scripts/engine_ab.sh (two engine builds in one program): builds, times, same trajectory.
add_test(NAME engine_ab COMMAND ${PROJECT_SOURCE_DIR}/tests/check_engine_ab.sh)
set_tests_properties(engine_ab PROPERTIES LABELS unit TIMEOUT 300 SKIP_RETURN_CODE 77)

# scripts/cluster_order.py (the clusters' bond-orientational order): its analytic limits, and a
# disordered liquid against an ordered solid run by granflow (a few seconds).
add_test(NAME cluster_order
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/check_cluster_order.py
          --granflow $<TARGET_FILE:granflow> --out ${CMAKE_BINARY_DIR}/cluster_order_out)
set_tests_properties(cluster_order PROPERTIES LABELS unit TIMEOUT 120)

# Between two thermal walls: the particles' steady channel profiles against the continuum's
# (Navier-Stokes with Enskog transport and the Maxwell-Smoluchowski temperature jump), and the
# continuum's spectral convergence with the grid (scripts/wall_profiles.py; about 15 s).
# Bounds: about twice the measured differences (n 0.033, T 0.097), well below what a broken
# wall condition gives (T 0.39 without the jump).
add_test(NAME wall_profiles
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/wall_profiles.py
          --granflow $<TARGET_FILE:granflow> --out ${CMAKE_BINARY_DIR}/wall_profiles
          --check --max-n-error 0.06 --max-T-error 0.15)
set_tests_properties(wall_profiles PROPERTIES LABELS validation TIMEOUT 600)

# Bounded libFuzzer runs (clang, ASan + UBSan) of the scene parser and the field-file reader:
# scripts/fuzz.sh builds them in build-fuzz/ and runs 40000 scene inputs and 2000 field files
# from a fixed seed (repeatable); any crash, sanitizer report or exception other than
# InputError fails.
add_test(NAME fuzz_parsers COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh --runs 40000)
set_tests_properties(fuzz_parsers PROPERTIES LABELS validation TIMEOUT 900)

# The distributed continuum against the one-rank one, on 2 ranks (run as root here and in CI,
# hence --allow-run-as-root; --oversubscribe where the machine has fewer cores).
if(GRANFLOW_HAVE_MPI)
  add_executable(granflow_mpi_tests mpi/test_distributed.cpp)
  target_link_libraries(granflow_mpi_tests PRIVATE granflow_continuum GTest::gtest)
  add_test(NAME mpi_distributed_rhs
    COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe -np 2
            $<TARGET_FILE:granflow_mpi_tests>)
  set_tests_properties(mpi_distributed_rhs PROPERTIES LABELS unit TIMEOUT 300)
endif()
if(GRANFLOW_HAVE_MPI)
  # The program on 1 and 2 ranks: fields, restarts across rank counts, refusals.
  add_test(NAME mpi_run_one_vs_two_ranks
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/check_mpi_run.py
            $<TARGET_FILE:granflow> ${MPIEXEC_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/mpi_run_out)
  set_tests_properties(mpi_run_one_vs_two_ranks PROPERTIES LABELS unit TIMEOUT 600)
endif()
if(GRANFLOW_HAVE_MPI)
  add_executable(mpi_bench bench/mpi_bench.cpp)
  target_link_libraries(mpi_bench PRIVATE granflow_continuum)
endif()
