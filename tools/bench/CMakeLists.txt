# Google Benchmark programs (not tests): figures go to BENCHMARKS.md.
file(GLOB CELLSPREAD_BENCHMARKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(bench_source ${CELLSPREAD_BENCHMARKS})
  get_filename_component(bench_name ${bench_source} NAME_WE)
  add_executable(${bench_name} ${bench_source})
  target_link_libraries(${bench_name} PRIVATE cellspread_core benchmark::benchmark cellspread_warnings)
  # The fixtures the tests, the verification cases and the benchmarks share (tests/helpers/).
  target_include_directories(${bench_name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # bench_step reads the paper preset from the source tree.
  target_compile_definitions(${bench_name} PRIVATE CELLSPREAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${bench_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/benchmarks)
endforeach()
