cmake_minimum_required(VERSION 3.25)
project(cellspread VERSION 0.1.0 LANGUAGES C CXX)

# cellspread: explicit Lagrangian FE model of cell spreading on elastic substrates
# (Fan & Li). Every dependency is a Debian 12 package (tools/install-deps.sh).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(CELLSPREAD_BUILD_TESTS "Build unit tests and verification programs" ON)
option(CELLSPREAD_BUILD_BENCHMARKS "Build Google Benchmark kernels" ON)
option(CELLSPREAD_WERROR "Treat warnings as errors" OFF)
option(CELLSPREAD_TRAP_FPE "Trap floating-point exceptions (invalid, divide-by-zero) in the program and tests" OFF)
option(CELLSPREAD_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)

# Install layout (`cmake --install`): bin/, lib/, include/cellspread/<room>/*.hpp, share/cellspread/.
include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GSL REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

# Warnings for our own targets only; third-party headers are SYSTEM includes.
add_library(cellspread_warnings INTERFACE)
target_compile_options(cellspread_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(CELLSPREAD_WERROR)
  target_compile_options(cellspread_warnings INTERFACE -Werror)
endif()

# Code version recorded in every output (git hash and dirty flag at configure time).
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE CELLSPREAD_GIT_HASH
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
execute_process(COMMAND git status --porcelain --untracked-files=no
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE CELLSPREAD_GIT_STATUS
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT CELLSPREAD_GIT_HASH)
  set(CELLSPREAD_GIT_HASH "unknown")
endif()
if(CELLSPREAD_GIT_STATUS)
  set(CELLSPREAD_GIT_DIRTY 1)
else()
  set(CELLSPREAD_GIT_DIRTY 0)
endif()

add_subdirectory(core)
add_subdirectory(tools)
# The installed `cellspread` is a plain copy of the build's: linked with its install run path,
# which is the build's (HDF5's folder, from the link line), so that installing rewrites nothing
# and the build tree's link line stays as it was (no space reserved for a rewrite).
set_target_properties(cellspread PROPERTIES BUILD_WITH_INSTALL_RPATH TRUE INSTALL_RPATH_USE_LINK_PATH TRUE)
# The studies (and their presets) beside the program: `cellspread run <prefix>/share/cellspread/
# studies/droplet2d.toml` works without the source tree (they are compiled in as well).
install(DIRECTORY studies/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cellspread/studies
  FILES_MATCHING PATTERN "*.toml")

if(CELLSPREAD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  add_subdirectory(verification)
endif()
if(CELLSPREAD_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(tools/bench)
  endif()
endif()
if(CELLSPREAD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CELLSPREAD_FUZZ needs clang (libFuzzer): use the `fuzz` preset")
  endif()
  add_subdirectory(tests/fuzz)
endif()
