gf_add_test(coupling_tests SOURCES test_drag.cpp test_centroid_transfer.cpp test_overlap.cpp test_settling.cpp test_beds.cpp test_schemes.cpp test_added_mass.cpp test_resolved.cpp test_resting_contact.cpp test_newton_drag.cpp test_momentum.cpp
  LIBS grainflow::coupling)
# Minimum fluidisation of a 3D bed (test_fluidisation.cpp, about 5 s of CPU; with the dense-bed rule about 3 s more).
gf_add_test(fluidisation_tests SOURCES test_fluidisation.cpp LIBS grainflow::coupling)
# The resolved sphere in 3D: held in a tube and its body-fitted control (test_resolved_3d.cpp, about 15 s of CPU) and ten Cate's
# settling sphere (test_resolved_3d_long.cpp, about 80 s: ctest -L long).
gf_add_test(resolved_3d_tests SOURCES test_resolved_3d.cpp LIBS grainflow::coupling)
add_executable(resolved_3d_long_tests test_resolved_3d_long.cpp)
target_link_libraries(resolved_3d_long_tests PRIVATE grainflow::coupling GTest::gtest_main grainflow_warnings)
gtest_discover_tests(resolved_3d_long_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS long TIMEOUT 600 ENVIRONMENT "GRAINFLOW_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# One model over d/h from 0.23 to 5.3: a fixed sphere in a triply periodic cube (test_semiresolved.cpp,
# 11 tests, about 100 s of CPU in all on a loaded machine, 2026-12-13 evening; the DISABLED default-model
# sweep about 10 s).
gf_add_test(semiresolved_tests SOURCES test_semiresolved.cpp LIBS grainflow::coupling)
# A packed bed at rest in a liquid carries hydrostatic pore pressure (test_hydrostatic.cpp, about 4.5 s of
# CPU per test, mostly the dry pour each process repeats).
gf_add_test(hydrostatic_tests SOURCES test_hydrostatic.cpp LIBS grainflow::coupling)
# Dense grains at the semi-resolved scale: a simple cubic fixed bed from h = 3 d to d/14, with and without
# the dense-bed rule (test_dense_semiresolved.cpp, 8 tests, about 16 s of CPU in all; the DISABLED sweep
# for the docs about 60 s).
gf_add_test(dense_semiresolved_tests SOURCES test_dense_semiresolved.cpp LIBS grainflow::coupling)
# Grains whose body crosses a periodic face: volume, periodicity and the array's drag across a face
# (test_periodic_transfer.cpp, about 14 s of CPU on a loaded machine).
gf_add_test(periodic_transfer_tests SOURCES test_periodic_transfer.cpp LIBS grainflow::coupling)
# The fluid's force on fixed grain sets: a fixed packed bed against its momentum balance and the drag law,
# a towed fixed grain at the unresolved scale (test_fixed_sets.cpp, a few seconds of CPU).
gf_add_test(fixed_set_force_tests SOURCES test_fixed_sets.cpp LIBS grainflow::coupling)
# A fixed set with free axes in a fluid: a porous plate's terminal velocity, a held load, a floor, the
# momentum exchange (test_free_sets.cpp, a few seconds of CPU).
gf_add_test(free_set_tests SOURCES test_free_sets.cpp LIBS grainflow::coupling)
# drag_linearisation = auto for a light set free along x whose slip is oblique to it (test_auto_drag_oblique.cpp,
# four one-step runs, under a second of CPU).
gf_add_test(auto_drag_oblique_tests SOURCES test_auto_drag_oblique.cpp LIBS grainflow::coupling)
# drag_linearisation = auto for a light free cluster whose two grains slip in different directions: the factor per
# step along its mode and across it (test_auto_drag_cluster.cpp, eight one-step runs, under a second of CPU).
gf_add_test(auto_drag_cluster_tests SOURCES test_auto_drag_cluster.cpp LIBS grainflow::coupling)
# drag_linearisation = newton in the predictor-corrector: a light grain's slip error factor per step
# against the predictor-corrector's, the corrector's exchange with the fluid (test_pc_newton_drag.cpp).
gf_add_test(pc_newton_drag_tests SOURCES test_pc_newton_drag.cpp LIBS grainflow::coupling)
# Free sets across the faces of a periodic box with a fluid: a set straddling a face against the same set away from
# it, the exact-momentum kick across the face, a restart (test_free_sets_periodic.cpp, a few seconds of CPU).
gf_add_test(free_set_periodic_tests SOURCES test_free_sets_periodic.cpp LIBS grainflow::coupling)
# exact_momentum's kick at nodes with a velocity condition: a closed box with walls or slip walls, grains thrown near
# them, and a periodic channel with a wall or slip bottom and a moving lid (the periodic images, a velocity condition
# with a velocity); the nodes keep their condition, fluid + grains + the boundaries' forces balance per step
# and a restart through the API bit for bit (test_wall_kick.cpp, nine tests, about 1.5 s of CPU).
gf_add_test(wall_kick_tests SOURCES test_wall_kick.cpp LIBS grainflow::coupling)
# The walls' share of the pore pressure in their reported force: a bed resting on the floor of a liquid at rest, the
# floor's force plus the contacts against the weight of liquid and grains, open lid and closed box, 2D and 3D, PCM and
# OCM, slip walls, a facet under two names, a wall inside the mesh (test_wall_pressure.cpp, twelve tests, under a
# second of CPU).
gf_add_test(wall_pressure_tests SOURCES test_wall_pressure.cpp LIBS grainflow::coupling)
# The combinations at periodic faces with a fluid that test_free_sets_periodic.cpp left: a 3D set about a tilted axis,
# a cluster member across the face (2D, 3D), OCM with exact_momentum at the face (2D, 3D) and at a corner, the angular
# balance over whole steps, sets with exact_momentum across the face (test_periodic_set_combinations.cpp, six tests,
# 0.1-3.6 s of CPU each on a loaded machine).
gf_add_test(periodic_set_combination_tests SOURCES test_periodic_set_combinations.cpp LIBS grainflow::coupling)
# The angular balance over whole steps in 3D (a rotor and a wheel about a tilted axis, the moment a vector, the axle's
# reaction across the axis) and of a 2D wheel (its centre moves: about the centre at the step's start and about a fixed
# point, with its orbital term), split term by term as the 2D rotor's (test_angular_balance.cpp, angular_balance.hpp).
gf_add_test(angular_balance_tests SOURCES test_angular_balance.cpp LIBS grainflow::coupling)
# The same balance with OCM shares (a 2D and a 3D rotor, a free cluster: its rotation's backward-Euler part that no
# kick returns) and in the predictor-corrector (the rotors: the corrector's fluid step at x*, the trapezoid's lag)
# (test_angular_balance_ocm_pc.cpp, angular_balance.hpp).
gf_add_test(angular_balance_ocm_pc_tests SOURCES test_angular_balance_ocm_pc.cpp LIBS grainflow::coupling)
# The predictor-corrector's angular balance of a rotor about a pivot and of wheels (free_rotation with free axes: 2D
# free along x, along x and y, 3D about a tilted axis), the trapezoid's lag with the moving centre's part
# (test_angular_balance_pc_sets.cpp, angular_balance.hpp).
gf_add_test(angular_balance_pc_set_tests SOURCES test_angular_balance_pc_sets.cpp LIBS grainflow::coupling)
# exact_momentum's kick for a free cluster next to a no-slip floor: the floor keeps its velocity and takes the
# cluster's turn's share (a slip floor its normal part), the cluster's angular row closes (test_wall_cluster_kick.cpp,
# four tests, about 1 s of CPU).
gf_add_test(wall_cluster_kick_tests SOURCES test_wall_cluster_kick.cpp LIBS grainflow::coupling)
# The coupled angular balance at walls: grains at a no-slip floor of a closed box, the walls' moment
# (fluid::Solver::torque) closing the identity of angular_balance.hpp (test_wall_angular_balance.cpp, about 2 s of CPU).
gf_add_test(wall_angular_balance_tests SOURCES test_wall_angular_balance.cpp LIBS grainflow::coupling)
# The implicit rotation of a free cluster in a fluid: its step against the test's own backward Euler of its
# generalised mass (2D 3x3, 3D 6x6), the exact-momentum balances, contacts through the same mass, a cluster at rest on
# a floor (test_cluster_rotation.cpp, four runs, a few seconds of CPU).
gf_add_test(cluster_rotation_tests SOURCES test_cluster_rotation.cpp LIBS grainflow::coupling)
# A freely rotating fixed set in a fluid: a rotor's drag balance and spin-down, a plate hinged far away
# against the translating set, a hinged flap's equilibrium, the angular momentum exchange
# (test_rotating_sets.cpp, a few seconds of CPU).
gf_add_test(rotating_set_tests SOURCES test_rotating_sets.cpp LIBS grainflow::coupling)
# A fixed set both translating and rotating in a fluid (a wheel): one grain as a free grain, the coupled
# implicit step, a stiff row to its terminal state, a symmetric ring (test_wheels.cpp, a few seconds of CPU).
gf_add_test(wheel_tests SOURCES test_wheels.cpp LIBS grainflow::coupling)
# A wheel with exact_momentum: the fluid-wheel momentum balance per step, one grain as a free grain, the coupled
# step's identity, a restart (test_wheel_momentum.cpp, a few seconds of CPU).
gf_add_test(wheel_momentum_tests SOURCES test_wheel_momentum.cpp LIBS grainflow::coupling)
# A wheel in a pressure gradient varying in time against its analytic motion, at the schemes' orders
# (test_wheel_gradient.cpp).
gf_add_test(wheel_gradient_tests SOURCES test_wheel_gradient.cpp LIBS grainflow::coupling)
