# A project outside cellspread, built against its installed package:
#   cmake -S tests/install -B <dir> -DCMAKE_PREFIX_PATH=<prefix>
# (tests/install/check_install.cmake, CTest install.find_package, installs, configures, builds
# and runs it.)
cmake_minimum_required(VERSION 3.25)
project(cellspread_install_check LANGUAGES C CXX)

# No C++ standard set here: cellspread::cellspread_core asks for C++20 itself.
find_package(cellspread REQUIRED)
if(NOT DEFINED cellspread_VERSION)
  message(FATAL_ERROR "cellspreadConfigVersion.cmake was not read (${cellspread_DIR})")
endif()
message(STATUS "cellspread ${cellspread_VERSION} from ${cellspread_DIR}")

add_executable(install_check main.cpp)
target_link_libraries(install_check PRIVATE cellspread::cellspread_core)
