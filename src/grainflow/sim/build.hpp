#pragma once
// From a case file to a ready grain system: materials and friction pairs, grain sets from their
// generators (lattice, random, single, CSV; spheres, rods, tetrominoes), boundaries (boxes,
// polylines, triangles, gmsh physical groups) with their prescribed motions, and validation.
#include <limits>
#include <string>
#include <vector>

#include "grainflow/grains/divergence.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/sim/case.hpp"

namespace grainflow::sim {

struct Names {
  std::vector<std::string> materials;  // material id -> name
  // [[grains]] entry i -> the first body it added (its bodies: up to the next entry's first); what a
  // refusal of a grain names the entry by (set_periodic)
  std::vector<std::size_t> set_first_body;
  // [[grains]] entry i -> its CSV file's line of each particle it added, in order (empty for an entry
  // not from a CSV file): what a refusal names a CSV grain's row by
  std::vector<std::vector<int>> csv_lines;
};

// When a grain is named (grain_name): at the case's build, a generated grain by its initial position ("initially
// at (x, y) m"), or during a run (run_refusal, run_divergence, the drag-validity warning) by its position when
// named ("now at (x, y) m": the system's, at the time the message gives)
enum class GrainAt { start, now };
// Grain p as a refusal names it (build_system's names): "grains[i], grain p (body b)", a CSV grain with its
// file and line, "grains[i], grain p (body b, pack.csv:7)", a generated one (a lattice or random fill) with its
// position, "grains[i], grain p (body b, initially at (0.012, 0.034) m)" (`at`; left out where not finite), as is a
// member of a `single` entry's cluster (a shape other than a sphere; a single sphere: its entry alone);
// without names by its index and body only.
template <int dim>
std::string grain_name(const Case& c, const Names& names, const grains::GrainSystem<dim>& system, int p,
                       GrainAt at = GrainAt::start);
// A grain refused during a run (a grains::GrainError thrown by a step, the grains' or the coupling's: a wall met
// through two periodic images, contact_setup.cpp; a grain over 32 of its images, overlap_transfer.cpp, or wider
// than the smallest period, dense_bed.cpp; a free set's resolved or shell-sampled grain, grain_forces.cpp; a grain
// wider than its elements with the centroid porosity or the predictor-corrector, drag_exchange.cpp),
// as the case names it: the where of grain_name (GrainAt::now), and "in step n (t = a s to b s): " before what
// happened. The grains keep their indices through a run (nothing reorders them), so build_system's names still
// hold.
template <int dim>
Error run_refusal(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                  const grains::GrainError& e, long step, double t, double dt);
// A grain refused by a case's set-up after build_system (a grains::GrainError: a coupled case's grains wider
// than their elements with the centroid porosity or the predictor-corrector, found at t = 0 by the coupled
// build, which `grainflow check` runs too), named as the initial refusals name it: the where of grain_name
// (GrainAt::start; GrainAt::now for a restart's refusal at load, of the checkpoint's grains), and `when` ("at
// t = 0 s (before step 1): ") before what happened.
template <int dim>
Error setup_refusal(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                    const grains::GrainError& e, const std::string& when, GrainAt at = GrainAt::start);
// A grain step that diverged (grains::GrainDivergenceError: velocities NaN or infinite), as the case names it:
// the first body found not finite by its first grain (grain_name), how many are, and the step and time;
// without such a body (the solve's impulses alone) the step and time only.
template <int dim>
DivergenceError run_divergence(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                               const grains::GrainDivergenceError& e, long step, double t, double dt);

// Builds the grain system described by the case. Throws grainflow::Error naming the key or grain
// for bad input (missing files, overlaps, grains outside the domain...).
// The fills keep clear of the periodic images (docs/grains.md, "Periodic boxes") in fill_box: the case's
// [periodic] box (periodic_box) for a grain-only case; a coupled case's caller gives the fluid's
// (coupled_periodic_box; the overload without it builds a coupled case's grains with no box).
template <int dim>
Names build_system(const Case& c, grains::GrainSystem<dim>& system);
template <int dim>
Names build_system(const Case& c, grains::GrainSystem<dim>& system, const grains::PeriodicBox<dim>& fill_box);

// build_system's names for a restarted run (a checkpoint holds none; what run_refusal and run_divergence name a
// grain by): the case's [[grains]] entries built again into a scratch system, quietly, with the same fill_box.
// The fills are deterministic and nothing reorders the grains during a run, so the entries make the same grains
// in the same order. Empty (the index naming) where that fails (a CSV file gone or changed since the run
// began) or makes other bodies or grains than system's (another count, or a grain of another body or radius: a CSV
// file edited with its row count kept). Costly as a build: call it on the error path.
template <int dim>
Names restart_names(const Case& c, const grains::GrainSystem<dim>& system, const grains::PeriodicBox<dim>& fill_box);

// Sets a boundary's prescribed motion, from the time `start` (-infinity: now) to motion_end (the
// grains module starts and stops it within the sub-steps that hold them). build_system does it for
// motion_start = 0, the run loop (start_due_motions) in the step that holds motion_start; the
// motion and its end are in every checkpoint written after that step.
template <int dim>
void start_motion(const BoundaryCase& b, grains::GrainSystem<dim>& system,
                  double start = -std::numeric_limits<double>::infinity());

// The fixed sets' motions (motion times, free axes; GrainSystem::set_fixed_motion): not in the grain
// state, so build_system sets them and a restart sets them again after loading the checkpoint.
template <int dim>
void set_fixed_motions(const Case& c, grains::GrainSystem<dim>& system);

// The grains' periodic box of a case (docs/grains.md, "Periodic boxes"): [periodic] x, y, z. In a
// coupled case (mesh_lo, mesh_hi: the fluid mesh's bounding box) the fluid's periodic boundary pairs
// give it: each offset must be along one axis and as long as the mesh there; a span given in
// [periodic] too must agree with it, and a periodic grain axis needs a periodic fluid one. Throws
// grainflow::Error naming the keys.
template <int dim>
grains::PeriodicBox<dim> periodic_box(const Case& c);
template <int dim>
grains::PeriodicBox<dim> coupled_periodic_box(const Case& c, const Vec<dim>& mesh_lo, const Vec<dim>& mesh_hi);
// system.set_periodic(box, the case's fixed-set tags), its errors prefixed with the case file and the key
// (a free set's: grains[i], or grains[i].free / .free_rotation for what its motion has; free_set_key).
// initial_overlaps false (a checkpoint's load): without the initial-overlap checks across the faces (the
// run's contacts there may overlap by up to its contact tolerance; GrainSystem::set_periodic).
// names (build_system's): a grain refused (a grains::GrainError: two overlapping across a face, a free
// grain overlapping a wall's periodic image, a free set's grain another fixed set's or a wall's image, a
// body outside the span, a fixed body outside a Lees-Edwards box's y span) is named with its [[grains]]
// entry, grains[i], and a CSV grain with its file and line (without them: by its index and body only); a
// pair names both grains.
template <int dim>
void set_periodic(const Case& c, const grains::PeriodicBox<dim>& box, grains::GrainSystem<dim>& system,
                  bool initial_overlaps = true, const Names& names = {});

// Solver parameters from [contact].
grains::SolverParameters solver_parameters(const ContactCase& contact);

// Offsets (in units of the sphere radius) of the spheres of a named shape, centred on the origin.
template <int dim>
std::vector<Vec<dim>> shape_offsets(const std::string& shape, int rod_spheres, int tetromino_index);

// A path named in a case file, relative to the case file's folder.
std::string resolve_relative(const std::string& case_path, const std::string& file);

}  // namespace grainflow::sim
