# libFuzzer targets (option CELLSPREAD_FUZZ, clang only; the `fuzz` preset, tools/fuzz.sh).
# The preset compiles everything with -fsanitize=fuzzer-no-link,address,undefined; the fuzz
# targets link libFuzzer's main with -fsanitize=fuzzer.
#
# The study parser and only what it needs from core (schema, the Lennard-Jones law of the
# derived adhesion work, the embedded studies that core/CMakeLists.txt generates).
add_library(cellspread_study_parser STATIC
  ${PROJECT_SOURCE_DIR}/core/params/study.cpp
  ${PROJECT_SOURCE_DIR}/core/params/schema.cpp
  ${PROJECT_SOURCE_DIR}/core/adhesion/lennard_jones.cpp
  ${PROJECT_BINARY_DIR}/core/embedded_studies.cpp)
target_include_directories(cellspread_study_parser PUBLIC ${PROJECT_SOURCE_DIR}/core)
target_link_libraries(cellspread_study_parser
  PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus PRIVATE cellspread_warnings)

set(CELLSPREAD_FUZZ_TARGETS fuzz_study)
foreach(target ${CELLSPREAD_FUZZ_TARGETS})
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE cellspread_study_parser cellspread_warnings)
  target_compile_definitions(${target} PRIVATE CELLSPREAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
