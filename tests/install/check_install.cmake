# CTest install.find_package (tests/CMakeLists.txt): installs the build BUILD_DIR into
# SCRATCH/prefix, configures and builds the outside project PROJECT_DIR (tests/install/) against
# it with the build's compilers and flags, and runs its program. Every step fails with its output.
#   cmake -DBUILD_DIR=... -DPROJECT_DIR=... -DSCRATCH=... -DGENERATOR=... [-DMAKE_PROGRAM=...]
#         -DC_COMPILER=... -DCXX_COMPILER=... [-DBUILD_TYPE=...] [-DC_FLAGS=...] [-DCXX_FLAGS=...]
#         [-DEXE_LINKER_FLAGS=...] -DLIBRARY=<libcellspread_core.a> -DPROGRAM=<cellspread>
#         -P check_install.cmake
cmake_minimum_required(VERSION 3.25)

foreach(var BUILD_DIR PROJECT_DIR SCRATCH GENERATOR C_COMPILER CXX_COMPILER LIBRARY PROGRAM)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "check_install.cmake: -D${var}=... is missing")
  endif()
endforeach()
foreach(built ${LIBRARY} ${PROGRAM})
  if(NOT EXISTS ${built})
    message(FATAL_ERROR "${built} is not built: build the targets cellspread_core and cellspread "
                        "(cmake --build ${BUILD_DIR}) before this test")
  endif()
endforeach()

set(prefix ${SCRATCH}/prefix)
set(outside ${SCRATCH}/build)
file(REMOVE_RECURSE ${SCRATCH})
file(MAKE_DIRECTORY ${SCRATCH})
unset(ENV{DESTDIR})  # the prefix itself, not a staging copy of it

# Runs one step; on failure prints its command and output and stops.
function(step name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " command "${ARGN}")
    message(FATAL_ERROR "${name} failed (${rc}):\n  ${command}\n${out}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

# (a) install
step("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
string(REGEX MATCHALL "-- Installing: " installed "${step_output}")
list(LENGTH installed installed_count)
message(STATUS "installed ${installed_count} files and folders into ${prefix}")
foreach(expected include/cellspread/params/study.hpp include/cellspread/adhesion/lennard_jones.hpp)
  if(NOT EXISTS ${prefix}/${expected})
    message(FATAL_ERROR "${prefix}/${expected} was not installed")
  endif()
endforeach()
file(GLOB_RECURSE config_files ${prefix}/*/cellspreadConfig.cmake)
if(NOT config_files)
  message(FATAL_ERROR "no cellspreadConfig.cmake under ${prefix}")
endif()

# (b) configure the outside project against the prefix alone
set(configure_args -S ${PROJECT_DIR} -B ${outside} -G ${GENERATOR}
  -DCMAKE_PREFIX_PATH=${prefix}
  -DCMAKE_C_COMPILER=${C_COMPILER} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
  "-DCMAKE_C_FLAGS=${C_FLAGS}" "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}"
  "-DCMAKE_EXE_LINKER_FLAGS=${EXE_LINKER_FLAGS}")
if(MAKE_PROGRAM)
  list(APPEND configure_args -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM})
endif()
if(BUILD_TYPE)
  list(APPEND configure_args -DCMAKE_BUILD_TYPE=${BUILD_TYPE})
endif()
step("configure of ${PROJECT_DIR}" ${CMAKE_COMMAND} ${configure_args})
file(STRINGS ${outside}/CMakeCache.txt found_dir REGEX "^cellspread_DIR:")
string(REGEX REPLACE "^[^=]*=" "" found_dir "${found_dir}")
file(REAL_PATH "${found_dir}" found_dir)
file(REAL_PATH "${prefix}" real_prefix)
string(FIND "${found_dir}" "${real_prefix}/" at)
if(NOT at EQUAL 0)
  message(FATAL_ERROR "find_package(cellspread) found ${found_dir}, not the package in ${prefix}")
endif()
message(STATUS "configured ${outside}: cellspread_DIR = ${found_dir}")

# (c) build and run
step("build of ${PROJECT_DIR}" ${CMAKE_COMMAND} --build ${outside})
message(STATUS "built ${outside}/install_check")
step("install_check" ${outside}/install_check)
string(STRIP "${step_output}" step_output)
message(STATUS "install_check: ${step_output}")
