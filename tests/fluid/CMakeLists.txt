gf_add_test(fluid_tests SOURCES test_fluid.cpp LIBS grainflow::fluid)
gf_add_test(fluid_backflow_tests SOURCES test_backflow.cpp LIBS grainflow::fluid)
gf_add_test(fluid_two_names_tests SOURCES test_two_names.cpp LIBS grainflow::fluid)
gf_add_test(fluid_boundary_setup_tests SOURCES test_boundary_setup.cpp LIBS grainflow::fluid grainflow::sim)
gf_add_test(fluid_slip_corner_tests SOURCES test_slip_corners.cpp LIBS grainflow::fluid)
gf_add_test(fluid_seam_and_shared_facets_tests SOURCES test_seam_and_shared_facets.cpp LIBS grainflow::fluid)
gf_add_test(fluid_slip_names_and_prescribed_facets_tests SOURCES test_slip_names_and_prescribed_facets.cpp
  LIBS grainflow::fluid)
gf_add_test(fluid_slip_flow_tests SOURCES test_slip_flow.cpp LIBS grainflow::fluid)
# The fluid's torque on a named boundary: Taylor-Couette (2D, 3D), about two centres (test_boundary_torque.cpp).
gf_add_test(fluid_boundary_torque_tests SOURCES test_boundary_torque.cpp LIBS grainflow::fluid)
gf_add_test(fluid_linear_solver_tests SOURCES test_linear_solvers.cpp LIBS grainflow::fluid)
# Verification runs of more than 20 s (ctest -L long; under 90 s each on one core, release build).
add_executable(fluid_long_tests test_fluid_long.cpp)
target_link_libraries(fluid_long_tests PRIVATE grainflow::fluid grainflow::mesh GTest::gtest_main grainflow_warnings)
gtest_discover_tests(fluid_long_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS long TIMEOUT 600 ENVIRONMENT "GRAINFLOW_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# The PETSc solve distributed over 2 MPI ranks (PETSc builds; label mpi): test_mpi.cpp under mpirun,
# the command line on 1 and 2 ranks compared (mpi_cli_run.sh), and the runs refused on 2 ranks.
if(GRAINFLOW_HAVE_PETSC AND MPIEXEC_EXECUTABLE)
  add_executable(fluid_mpi_tests test_mpi.cpp)
  target_link_libraries(fluid_mpi_tests PRIVATE grainflow::fluid grainflow::mesh grainflow::io MPI::MPI_CXX
    GTest::gtest_main grainflow_warnings)
  # Open MPI refuses more ranks than cores (CI machines with one core) and root without these.
  execute_process(COMMAND ${MPIEXEC_EXECUTABLE} --version OUTPUT_VARIABLE mpiexec_version ERROR_QUIET)
  set(mpi_flags ${MPIEXEC_PREFLAGS})
  if(mpiexec_version MATCHES "Open MPI|OpenRTE")
    list(APPEND mpi_flags --oversubscribe)
  endif()
  set(mpirun_2 ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${mpi_flags})
  set(mpi_environment OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1)
  add_test(NAME FluidMpi.TwoRanksMatchDirectSolve
    COMMAND ${mpirun_2} $<TARGET_FILE:fluid_mpi_tests> --gtest_filter=Distributed.*)
  string(REPLACE ";" " " mpirun_2_line "${mpirun_2}")
  add_test(NAME FluidMpi.CliTwoRanksMatchOneRank
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mpi_cli_run.sh $<TARGET_FILE:grainflow> "${mpirun_2_line}"
      $<TARGET_FILE:fluid_mpi_tests> ${PROJECT_SOURCE_DIR}/examples/porous-channel-2d/case.toml
      ${CMAKE_CURRENT_BINARY_DIR}/mpi_cli)
  add_test(NAME FluidMpi.UmfpackOnTwoRanksIsRefused
    COMMAND ${mpirun_2} $<TARGET_FILE:grainflow> run ${PROJECT_SOURCE_DIR}/examples/cavity-2d/case.toml
      -o ${CMAKE_CURRENT_BINARY_DIR}/mpi_umfpack -q)
  add_test(NAME FluidMpi.GrainRunOnTwoRanksIsRefused
    COMMAND ${mpirun_2} $<TARGET_FILE:grainflow> run ${PROJECT_SOURCE_DIR}/examples/tetris-2d/case.toml
      -o ${CMAKE_CURRENT_BINARY_DIR}/mpi_grains -q)
  # An error on rank 0 only (its output directory is a file; rank 1 writes nothing and goes on into
  # the solver's first collective call): rank 0 reports it and ends the job instead of both waiting.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/mpi_not_a_directory "a file where the output directory should be\n")
  add_test(NAME FluidMpi.ErrorOnOneRankEndsTheJob
    COMMAND ${mpirun_2} $<TARGET_FILE:grainflow> run ${PROJECT_SOURCE_DIR}/examples/cavity-2d/case.toml
      -o ${CMAKE_CURRENT_BINARY_DIR}/mpi_not_a_directory -q --set fluid.linear_solver=petsc)
  set_tests_properties(FluidMpi.TwoRanksMatchDirectSolve FluidMpi.CliTwoRanksMatchOneRank
    FluidMpi.UmfpackOnTwoRanksIsRefused FluidMpi.GrainRunOnTwoRanksIsRefused FluidMpi.ErrorOnOneRankEndsTheJob
    PROPERTIES LABELS mpi TIMEOUT 120 PROCESSORS 2 ENVIRONMENT "${mpi_environment}")
  # The error and nothing else: the message of rank 0, and no rank left waiting (the test ends).
  set_tests_properties(FluidMpi.UmfpackOnTwoRanksIsRefused PROPERTIES
    PASS_REGULAR_EXPRESSION "grainflow: error: [^\n]*UMFPACK is a serial solver: it cannot solve on 2 MPI ranks")
  set_tests_properties(FluidMpi.GrainRunOnTwoRanksIsRefused PROPERTIES
    PASS_REGULAR_EXPRESSION "grainflow: error: [^\n]*this 2D run cannot run on 2 MPI ranks")
  set_tests_properties(FluidMpi.ErrorOnOneRankEndsTheJob PROPERTIES
    PASS_REGULAR_EXPRESSION "grainflow \\(MPI rank 0 of 2\\): error: [^\n]*cannot create directory[^\n]*\n\\(the other ranks did not fail within [0-9.e+]+ s: aborting the MPI job\\)")
endif()
# Reuse of the LU factorisation (fluid.reuse_factorisation): against the direct solve, and restarts.
gf_add_test(fluid_reuse_tests SOURCES test_factorisation_reuse.cpp
  LIBS grainflow::fluid grainflow::coupling grainflow::sim grainflow::io grainflow::mesh)
target_compile_definitions(fluid_reuse_tests PRIVATE GRAINFLOW_FALLBACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
