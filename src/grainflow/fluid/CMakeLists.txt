find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(UMFPACK_LIBRARY umfpack REQUIRED)
find_library(AMD_LIBRARY amd REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)

# The optional PETSc back end (GRAINFLOW_WITH_PETSC, top-level CMakeLists.txt): petsc_solver.cpp
# when PETSc was found, else a stand-in whose factory says how to get it.
if(GRAINFLOW_HAVE_PETSC)
  set(petsc_source petsc_solver.cpp)
else()
  set(petsc_source petsc_unavailable.cpp)
endif()

add_library(grainflow_fluid boundary_setup.cpp linear_solver.cpp ${petsc_source} solver.cpp)
add_library(grainflow::fluid ALIAS grainflow_fluid)
target_link_libraries(grainflow_fluid PUBLIC grainflow::core grainflow::mesh
  PRIVATE ${UMFPACK_LIBRARY} ${AMD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} grainflow_warnings)
target_include_directories(grainflow_fluid SYSTEM PRIVATE ${UMFPACK_INCLUDE_DIR})
if(GRAINFLOW_HAVE_PETSC)
  target_link_libraries(grainflow_fluid PRIVATE PkgConfig::PETSc MPI::MPI_CXX)
endif()
