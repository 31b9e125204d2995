# The command-line program `cellspread` (tools/cli/): params, run, --describe.
add_executable(cellspread cli/main.cpp)
target_link_libraries(cellspread PRIVATE cellspread_core CLI11::CLI11 cellspread_warnings)
set_target_properties(cellspread PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
