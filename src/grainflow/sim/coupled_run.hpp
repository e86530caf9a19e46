#pragma once
// A coupled run: the grains of a case ([[grains]], [[boundaries]], [contact]) in its fluid ([fluid]
// with a mesh), advanced by coupling::CoupledStepper (porosity -> fluid step with implicit drag ->
// fluid force on the grains -> grain sub-steps) with the options of [coupling], through the one run
// loop (run_loop.hpp). Everything is written atomically.
//
// Output directory layout:
//   case.toml          the resolved case (absolute file paths): what `restart` reads
//   grains.pvd         grains_NNNNNN.vtp (as a grain run, plus the point array fluid_force [N])
//   contacts.pvd, boundaries.pvd
//   fluid.pvd          fluid_NNNNNN.vtu (point data: velocity, pressure, porosity, solid_flux,
//                      drag_coefficient gamma [kg/(m^3 s)])
//   monitors.csv       one row per step: the grain columns, the fluid columns (fluid_iterations,
//                      fluid_change, divergence_norm, max_fluid_speed, fluid_assembly_time,
//                      fluid_solve_time, flux_NAME, fluid_force_NAME_x/y(/z), fluid_torque_NAME_z
//                      (3D _x/_y/_z: about the origin)), the coupling counters
//                      (porosity_clamps, max_solid_fraction, grains_outside_mesh,
//                      outside_drag_validity, max_implicit_factor, explicit_unstable,
//                      max_divergence) and the volume balance (fluid_volume = sum_i eps_i V_i,
//                      grain_volume, volume_error = (fluid_volume + grain_volume - |mesh|) / |mesh|),
//                      the dense-bed rule's dense_smoothed_grains and smoothing_passes
//   checkpoint.bin     grains then fluid (exact restart)
//   final.png          2D: the fluid velocity magnitude with the grains drawn over it
//   log.txt
// The porosity written at an output time is the one the last fluid step used (from the grain
// positions at the step's start; at time 0, from the initial positions).
#include <memory>
#include <string>

#include "grainflow/sim/case.hpp"
#include "grainflow/sim/run_loop.hpp"
#include "grainflow/sim/simulation.hpp"

namespace grainflow::sim {

// [[grains]] and fluid.mesh both given.
bool is_coupled_case(const Case& c);

RunSummary run_coupled_case(const Case& c, const RunSettings& settings);
// Continues the coupled run in settings.output_dir from its checkpoint; c is its resolved case.
RunSummary restart_coupled_run(const Case& c, const RunSettings& settings);
// Builds grains and fluid and checks that the grains lie inside the mesh; returns a one-line
// description.
std::string check_coupled_case(const Case& c);
// The coupled model of the run loop, for a caller that drives it (c must outlive it).
std::unique_ptr<RunModel> make_coupled_model(const Case& c);

}  // namespace grainflow::sim
