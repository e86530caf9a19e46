# The command line as a user meets it: help, bad input (clear message, non-zero exit), a killed run.
set(GF $<TARGET_FILE:grainflow>)
set(EXPECT_FAILURE ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.sh)
set(BAD ${CMAKE_CURRENT_SOURCE_DIR}/bad)

add_test(NAME cli.help COMMAND ${GF} --help)
foreach(example tetris-2d mixer-3d column-collapse-2d cavity-2d porous-channel-2d cylinder-2d rayleigh-taylor-2d jigging-2d avalanche-2d immersed-collapse-2d sedimentation-2d porous-piston-2d)
  add_test(NAME cli.check_example.${example} COMMAND ${GF} check -q ${PROJECT_SOURCE_DIR}/examples/${example}/case.toml)
endforeach()
# sedimentation-3d asks for fluid.linear_solver = "petsc": checked only in a build with PETSc (without it
# the check's error naming that key is the expected answer).
if(GRAINFLOW_HAVE_PETSC)
  add_test(NAME cli.check_example.sedimentation-3d COMMAND ${GF} check -q ${PROJECT_SOURCE_DIR}/examples/sedimentation-3d/case.toml)
endif()

foreach(case_and_regex
    "unknown_key.toml|unknown_key.toml:5.*unknown key time.ennd.*did you mean time.end"
    "wrong_type.toml|wrong_type.toml:4.*radius must be a number"
    "negative_radius.toml|negative_radius.toml:6.*radius = -0.001 is out of range"
    "nan.toml|nan.toml:3.*must be finite"
    "syntax.toml|syntax.toml:2.*TOML syntax error"
    "missing_mesh.toml|no_such_mixer.geo"
    "missing_group.toml|propeller"
    "overlap.toml|overlap"
    "outside.toml|outside"
    "missing_csv.toml|grains_that_are_not_there.csv"
    "coupled_drag.toml|coupled_drag.toml:11.*coupling.drag.*did you mean .gidaspow."
    "coupled_outside.toml|grain 0 .*outside.*fluid")
  string(REPLACE "|" ";" parts "${case_and_regex}")
  list(GET parts 0 file)
  list(GET parts 1 regex)
  add_test(NAME cli.bad_input.${file} COMMAND ${EXPECT_FAILURE} "${regex}" ${GF} check ${BAD}/${file})
endforeach()
add_test(NAME cli.bad_input.missing_case COMMAND ${EXPECT_FAILURE} "nowhere.toml" ${GF} run nowhere.toml)
add_test(NAME cli.bad_input.bad_override COMMAND ${EXPECT_FAILURE} "--set time.dt.*out of range"
  ${GF} check ${PROJECT_SOURCE_DIR}/examples/tetris-2d/case.toml --set time.dt=-1)
add_test(NAME cli.bad_input.backflow_on_wall COMMAND ${EXPECT_FAILURE}
  "fluid.boundaries.0..backflow_stabilisation is only used with type = .open."
  ${GF} check ${PROJECT_SOURCE_DIR}/examples/avalanche-2d/case.toml --set fluid.boundaries[0].backflow_stabilisation=0.5)
add_test(NAME cli.bad_input.restart_nothing COMMAND ${EXPECT_FAILURE} "no case.toml" ${GF} restart ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME cli.restart_refused_at_load COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/restart_refused_at_load.sh ${GF})
add_test(NAME cli.demo_runs_the_coupled_showcase COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/demo.sh ${GF})
add_test(NAME cli.killed_run_is_readable_and_restarts COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/killed_run.sh ${GF} ${PROJECT_SOURCE_DIR})
