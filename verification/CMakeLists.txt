# Verification cases (CTest label `verification`): each verification/<name>.cpp is a small
# named program that asserts one analytic value and prints its measured error; it exits 0
# when the value holds within the tolerance written beside it.
file(GLOB CELLSPREAD_VERIFICATION_CASES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(case_source ${CELLSPREAD_VERIFICATION_CASES})
  get_filename_component(case_name ${case_source} NAME_WE)
  add_executable(${case_name} ${case_source})
  target_link_libraries(${case_name} PRIVATE cellspread_fpe_traps cellspread_core GSL::gsl cellspread_warnings)
  # The fixtures the tests, the cases and the benchmarks share (tests/helpers/).
  target_include_directories(${case_name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  set_target_properties(${case_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/verification)
  add_test(NAME verify.${case_name} COMMAND ${case_name})
  # Passive OpenMP waiting: ctest runs two cases at once on two cores (tests/CMakeLists.txt).
  set_tests_properties(verify.${case_name} PROPERTIES LABELS verification TIMEOUT 300
    ENVIRONMENT OMP_WAIT_POLICY=passive)
endforeach()
