# Unit tests (GoogleTest, CTest label `unit`): one binary, one CTest entry per test case.
include(GoogleTest)
file(GLOB CELLSPREAD_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# Every test binary traps floating-point exceptions when CELLSPREAD_TRAP_FPE is on
# (helpers/fpe_traps.cpp, a static initializer; an object library so that it is always linked).
add_library(cellspread_fpe_traps OBJECT helpers/fpe_traps.cpp)
target_link_libraries(cellspread_fpe_traps PRIVATE cellspread_core cellspread_warnings)
add_executable(cellspread_unit_tests ${CELLSPREAD_UNIT_TESTS})
# A second process for the tests that read an HDF5 file while it is being written.
add_executable(series_reader helpers/series_reader.cpp)
target_link_libraries(series_reader PRIVATE cellspread_fpe_traps cellspread_core cellspread_warnings)
target_link_libraries(cellspread_unit_tests PRIVATE cellspread_fpe_traps cellspread_cli cellspread_core GSL::gsl GTest::gtest_main
  cellspread_warnings)
target_compile_definitions(cellspread_unit_tests PRIVATE
  CELLSPREAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CELLSPREAD_EXE="$<TARGET_FILE:cellspread>"
  CELLSPREAD_SERIES_READER="$<TARGET_FILE:series_reader>")
add_dependencies(cellspread_unit_tests cellspread series_reader)
# ctest runs two tests at once on two cores: passive waiting keeps a test whose OpenMP team
# shares a core from spinning at every barrier (20x slowdowns seen with active waiting).
# The patch tests and the homogeneous-stretch check (suite FemPatch), the interface forces
# against central differences of their energies, and the contact line's Young balance assert
# analytic values: they carry the `verification` label, everything else `unit`.
set(CELLSPREAD_VERIFICATION_TESTS "FemPatch/*:*.ForcesAreMinusEnergyGradient*:TensionContactLine.*")
# What a user computed is never lost (test_reliability.cpp: races, full disks, damaged and
# foreign checkpoints, signals, sweeps): the `reliability` label.
set(CELLSPREAD_RELIABILITY_TESTS "Reliability*.*")
gtest_discover_tests(cellspread_unit_tests TEST_FILTER "${CELLSPREAD_RELIABILITY_TESTS}" TEST_PREFIX "reliability."
  NO_PRETTY_TYPES NO_PRETTY_VALUES PROPERTIES LABELS reliability ENVIRONMENT OMP_WAIT_POLICY=passive DISCOVERY_TIMEOUT 60)
gtest_discover_tests(cellspread_unit_tests TEST_FILTER "-${CELLSPREAD_VERIFICATION_TESTS}:${CELLSPREAD_RELIABILITY_TESTS}"
  NO_PRETTY_TYPES NO_PRETTY_VALUES PROPERTIES LABELS unit ENVIRONMENT OMP_WAIT_POLICY=passive DISCOVERY_TIMEOUT 60)
gtest_discover_tests(cellspread_unit_tests TEST_FILTER "${CELLSPREAD_VERIFICATION_TESTS}" TEST_PREFIX "verify."
  NO_PRETTY_TYPES NO_PRETTY_VALUES PROPERTIES LABELS verification ENVIRONMENT OMP_WAIT_POLICY=passive DISCOVERY_TIMEOUT 60)
# The Python results loader (tools/cellspread_results.py) against a tiny 2D run of the built
# binary, in a scratch folder under the build tree; skipped (exit 77) where /usr/bin/python3 has
# no h5py or numpy.
add_test(NAME python.results_loader
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_results_loader.py $<TARGET_FILE:cellspread>
          ${CMAKE_CURRENT_BINARY_DIR}/results_loader_scratch)
set_tests_properties(python.results_loader PROPERTIES LABELS unit SKIP_RETURN_CODE 77 TIMEOUT 300
  ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=passive")
# The grid convergence index and Richardson estimate of tools/convergence.py on series with a
# known limit (pure Python, no run).
add_test(NAME python.convergence COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_convergence.py)
set_tests_properties(python.convergence PROPERTIES LABELS unit TIMEOUT 60)
# The installed package: tests/install/check_install.cmake runs `cmake --install` of this build
# into a scratch prefix, configures the outside project tests/install/ against it
# (find_package(cellspread), cellspread::cellspread_core) with this build's compilers and
# flags, builds it and runs its program. Needs cellspread_core and cellspread built, as every
# test here needs the build.
add_test(NAME install.find_package
  COMMAND ${CMAKE_COMMAND}
          -DBUILD_DIR=${CMAKE_BINARY_DIR}
          -DPROJECT_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install
          -DSCRATCH=${CMAKE_CURRENT_BINARY_DIR}/install_scratch
          "-DGENERATOR=${CMAKE_GENERATOR}" "-DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}"
          "-DC_COMPILER=${CMAKE_C_COMPILER}" "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}"
          "-DBUILD_TYPE=${CMAKE_BUILD_TYPE}"
          "-DC_FLAGS=${CMAKE_C_FLAGS}" "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"
          "-DEXE_LINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
          -DLIBRARY=$<TARGET_FILE:cellspread_core> -DPROGRAM=$<TARGET_FILE:cellspread>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.cmake)
set_tests_properties(install.find_package PROPERTIES LABELS unit TIMEOUT 300
  ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=passive")
# The SLURM tests (label `slurm`, tests/test_slurm.sh, run as root): a one-node cluster of
# Debian's packages started for the test (tools/slurm-cluster.sh) and stopped on every way out;
# a sweep submitted as one job array, one case requeued mid-run, every case bitwise equal to a
# local -j 2 run; a figures run whose drawing job waits for its run (afterok) and is cancelled
# when the run fails. Skipped (exit 77) only where SLURM's programs are not installed. One at
# a time (RESOURCE_LOCK): each starts its own cluster on the machine's cores.
foreach(mode sweep figures)
  add_test(NAME slurm.${mode}
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm.sh $<TARGET_FILE:cellspread> ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/slurm_scratch/${mode} ${mode})
  set_tests_properties(slurm.${mode} PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 300
    RESOURCE_LOCK slurm_cluster ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=passive")
endforeach()
