add_subdirectory(gate)
add_subdirectory(nn)
