# benchmarks: each module adds its own file here
add_subdirectory(fluid)
add_subdirectory(grains)
add_subdirectory(coupling)
add_subdirectory(io)
