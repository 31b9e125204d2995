# The cellspread library. Folders are named for what the model is made of:
# mesh/ (generators, quality), adhesion/ (Lennard-Jones psi(s), surface-surface law),
# params/ (parameter structs, schema, study files, derived physics), io/ (HDF5 + XDMF, JSON),
# util/ (errors, version).
file(GLOB CELLSPREAD_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(cellspread_core STATIC ${CELLSPREAD_CORE_SOURCES})
target_include_directories(cellspread_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(cellspread_core SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(cellspread_core
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX ${HDF5_C_LIBRARIES} tomlplusplus::tomlplusplus
  PRIVATE cellspread_warnings)
target_compile_definitions(cellspread_core PRIVATE
  CELLSPREAD_VERSION="${PROJECT_VERSION}"
  CELLSPREAD_GIT_HASH="${CELLSPREAD_GIT_HASH}"
  CELLSPREAD_GIT_DIRTY=${CELLSPREAD_GIT_DIRTY}
  CELLSPREAD_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
  CELLSPREAD_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  CELLSPREAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(cellspread_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
