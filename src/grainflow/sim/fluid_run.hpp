#pragma once
// A fluid-only run: the [fluid] table of a case (fluid_case.hpp) solved on its gmsh mesh, either once
// to the steady state or in backward-Euler steps of time.dt up to time.end, with monitors every step,
// fields at output.interval, checkpoints and exact restart. Everything is written atomically.
//
// Output directory layout:
//   case.toml          the resolved case (absolute mesh path): what `restart` reads
//   fluid.pvd          fluid_NNNNNN.vtu (point data: velocity, pressure, porosity, drag)
//   monitors.csv       one row per step: time, step, iterations, change, divergence norm, maximum
//                      speed, assembly/solve/wall seconds, then flux_NAME, force_NAME_x/y(/z) and
//                      torque_NAME_z (3D _x/_y/_z, about the origin) for every [[fluid.boundaries]] entry
//   checkpoint.bin     the last checkpoint (exact restart)
//   final.png          the velocity magnitude of the last state (3D: on the mid-plane slice)
//   log.txt
#include <string>

#include "grainflow/sim/case.hpp"
#include "grainflow/sim/simulation.hpp"

namespace grainflow::sim {

// fluid.mesh is set and there are no grains (with grains: coupled_run.hpp).
bool is_fluid_case(const Case& c);

// Runs a fluid-only case from its initial state.
RunSummary run_fluid_case(const Case& c, const RunSettings& settings);
// Continues the fluid run in settings.output_dir from its checkpoint; c is its resolved case.
RunSummary restart_fluid_run(const Case& c, const RunSettings& settings);
// Reads the mesh and sets the boundary conditions and fields up (names checked against the mesh);
// returns a one-line description.
std::string check_fluid_case(const Case& c);

// Picture of a field (default: the velocity magnitude) of a fluid .vtu, what final.png shows: the
// triangles in 2D; in 3D the slice through the middle of the mesh normal to its shortest extent (z on
// a tie), seen orthographically.
void render_fluid_picture(const std::string& png_path, const std::string& vtu_path, const std::string& title,
                          const std::string& field = "velocity", int width_px = 1200);

}  // namespace grainflow::sim
