# The command-line program `cellspread` (tools/cli/): params, run, sweep, figures, --describe.
# What only the program does (sweeps and figures as child processes, their one process pool)
# is the library cellspread_cli, which the tests of those commands link too.
add_library(cellspread_cli STATIC cli/figures.cpp cli/process_pool.cpp cli/sweep.cpp)
target_include_directories(cellspread_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cellspread_cli PUBLIC cellspread_core PRIVATE cellspread_warnings)
# figures finds the studies and drawing scripts of the source tree it was built from.
target_compile_definitions(cellspread_cli PRIVATE CELLSPREAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(cellspread cli/main.cpp)
target_link_libraries(cellspread PRIVATE cellspread_cli CLI11::CLI11 cellspread_warnings)
set_target_properties(cellspread PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# `cmake --install`: the program in bin/; the results loader and the plotting scripts in
# share/cellspread/tools/.
install(TARGETS cellspread RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${CMAKE_CURRENT_SOURCE_DIR}/plot_speed.py ${CMAKE_CURRENT_SOURCE_DIR}/plot_spreading.py
  ${CMAKE_CURRENT_SOURCE_DIR}/plot_stiffness.py ${CMAKE_CURRENT_SOURCE_DIR}/plot_young.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/cellspread/tools)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/cellspread_results.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/cellspread/tools)
