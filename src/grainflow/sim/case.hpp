#pragma once
// The case file, as typed structs. Every key is declared once, in a describe() below, with its
// default (the member initialiser), unit and meaning; docs/case-files.md is generated from these
// declarations (`grainflow reference`) and a test checks that the committed file is up to date.
#include <string>
#include <vector>

#include "grainflow/config/schema.hpp"
#include "grainflow/sim/fluid_case.hpp"

namespace grainflow::sim {

struct TimeCase {
  double dt = 1e-3;  // outer time step [s]
  double end = 1.0;  // end time [s]
  void describe(config::Visitor& v);
};

// [periodic]: the grains' periodic box (docs/grains.md, "Periodic boxes"); an axis whose span is
// empty is not periodic. A coupled case takes it from the fluid's periodic pairs (build.hpp).
struct PeriodicCase {
  std::vector<double> x{}, y{}, z{};  // [min, max] along the axis [m]; empty = not periodic
  double shear_rate = 0.0;            // gamma_dot of Lees-Edwards boundaries [1/s]; 0 = none
  bool affine_velocity = false;       // add gamma_dot (y - y_mid) e_x to the grains' initial velocities
  void describe(config::Visitor& v);
  bool any() const { return !x.empty() || !y.empty() || !z.empty(); }
};

struct OutputCase {
  double interval = 0.02;              // time between field outputs [s]
  double checkpoint_interval = 0.1;    // time between checkpoints [s]; 0 = only at the end
  bool contacts = true;                // write the contact network
  bool progress = true;                // progress line on a terminal
  std::string colour_by = "velocity";  // field for the PNG of the last state
  void describe(config::Visitor& v);
};

struct ContactCase {
  double tolerance = 1e-3;     // largest interpenetration accepted, relative to the smallest radius [-]
  int max_iterations = 2000;   // Gauss-Seidel sweeps per sub-step
  int min_substeps = 1;        // sub-steps per outer step, at least
  int max_substeps = 1 << 14;  // sub-steps per outer step, at most (after halvings)
  double alert_distance = 0;   // contact alert distance [m]; 0 = half the smallest radius
  double friction = 0.3;       // Coulomb friction of material pairs not listed in [[friction]] [-]
  double rolling_friction = 0;  // rolling resistance mu_r of the pairs not listed in [[friction]] [-]
  // "apgd": + the whole-network accelerator (SolverParameters::network_solver); "gauss-seidel-cg": + the
  // whole-network correction (SolverParameters::network_correction)
  std::string solver = "gauss-seidel";
  double allowed_overlap = 0.5;  // SolverParameters::allowed_overlap, relative to the tolerance [-]
  double rest_tolerance = 0.1;   // SolverParameters::rest_tolerance, relative to the tolerance [-]
  double relaxation = 1.5;      // SolverParameters::relaxation: over-relaxation of the normal updates [-]
  double worklist = 0.5;        // SolverParameters::worklist: worklist sweeps' threshold, of the tolerance; 0 = off [-]
  double warm_start_extrapolation = 0.0;  // SolverParameters::warm_start_extrapolation; 0 = off [-]
  int anderson_depth = 0;       // SolverParameters::anderson_depth: Anderson mixing of the sweeps; 0 = off
  int anderson_delay = 10;      // SolverParameters::anderson_delay: plain sweeps before the first mix
  void describe(config::Visitor& v);
};

struct MaterialCase {
  std::string name = "grain";
  double density = 2500;  // [kg/m^3]
  void describe(config::Visitor& v);
};

struct FrictionCase {
  std::vector<std::string> pair;  // two material names (grain or boundary materials)
  // Omitted in a case file: contact.friction and contact.rolling_friction (Case::describe).
  double mu = 0.3;                // Coulomb friction coefficient [-]
  double rolling_friction = 0;    // rolling resistance mu_r [-] (GrainSystem::set_rolling_friction)
  void describe(config::Visitor& v);
};

struct GrainSetCase {
  std::string generator = "lattice";  // lattice | random | single | csv
  std::string shape = "sphere";       // sphere (a disk in 2D), rod, tetromino-*, tetromino
  std::vector<double> min{}, max{};   // region to fill [m]
  std::vector<double> position{};     // centre of a single grain [m]
  std::vector<double> velocity{};     // initial velocity (a fixed set's: held) [m/s]
  std::vector<double> angular_velocity{};  // initial (fixed: held) spin about each body's centre [rad/s]
  bool fixed = false;                 // kinematic bodies: move with velocity and angular_velocity
  std::string tag{};                  // a fixed set's name in the force report; empty = "grains<index>"
  double motion_start = 0;            // fixed set: its motion starts then [s]
  double motion_end = 0;              // fixed set: at rest from then on [s]; 0 = never
  std::vector<std::string> free{};    // fixed set: axes along which it moves freely as one body
  std::vector<double> load{};         // fixed set with free axes: constant external force [N; 2D N/m]
  double mass = 0;                    // its mass along the free axes [kg; 2D kg/m]; 0 = its grains'
  bool free_rotation = false;         // fixed set: turns freely as one body about its centre or pivot
  std::vector<double> rotation_axis{0, 0, 1};  // its axis direction (3D: any, "x" = [1, 0, 0]...; 2D: z)
  std::vector<double> pivot{};        // the fixed point it turns about [m]; empty = its centre of mass
  double torque = 0;                  // constant torque about the axis [N m; 2D N m/m]
  double inertia = 0;                 // moment of inertia about the axis [kg m^2; 2D kg m]; 0 = its grains'
  double radius = 1e-3;               // radius (smallest radius if radius_max is set) [m]
  double radius_max = 0;              // largest radius for polydisperse sets [m]; 0 = monodisperse
  std::string distribution = "uniform";
  int count = 0;                      // grains to place; 0 = fill the region
  int rod_spheres = 3;                // spheres in a rod
  std::string material = "grain";
  std::string file{};                 // CSV file (generator = csv)
  int seed = 1;                       // random seed
  void describe(config::Visitor& v);
};

struct BoundaryCase {
  std::string name = "wall";          // tag: forces are reported per name
  std::string shape = "box";          // box | polyline | triangles | mesh
  std::vector<double> min{}, max{};   // box corners [m]
  std::vector<double> points{};       // flat coordinates of a polyline (2D) or triangles (3D) [m]
  bool closed = false;                // polyline: join the last point to the first
  bool open_top = true;               // box: leave the top (largest y in 2D, z in 3D) open
  std::string file{};                 // gmsh .msh/.geo file (shape = mesh)
  std::vector<std::string> groups{};  // physical groups to take from the mesh
  double scale = 1.0;                 // mesh coordinates are multiplied by this [-]
  std::string material = "wall";
  std::vector<double> velocity{};          // prescribed translation velocity [m/s]
  std::vector<double> angular_velocity{};  // prescribed rotation [rad/s] (2D: one value; 3D: a vector)
  std::vector<double> centre{};            // centre of rotation [m]
  double motion_start = 0;                 // time at which the prescribed motion starts [s]
  double motion_end = 0;                   // time at which it ends, at rest from then on [s]; 0 = never
  void describe(config::Visitor& v);
};

// [coupling]: how grains and fluid exchange porosity and forces in a case with both [[grains]] and
// fluid.mesh (coupled_run.hpp; the model is coupling/coupled_stepper.hpp, documented in
// docs/coupling.md).
struct CouplingCase {
  std::string drag = "di_felice";   // drag law (coupling/drag.hpp names)
  std::string porosity = "pcm";     // pcm (particle centroid) | ocm (exact overlap)
  double max_solid_fraction = 0.9;  // phi above it is clamped (warned once, counted) [-]
  bool implicit_grain_drag = true;  // backward-Euler drag on the grains (false: explicit)
  bool implicit_pressure = true;    // grains' response to the pressure change inside the fluid solve
  std::string scheme = "staggered";  // staggered | predictor_corrector
  double resolved_penalty = 1000.0;  // penalisation of grains wider than their elements, x mu / h^2 [-]
  bool shell_sampled_drag = true;    // dilute 3D grains at d/h 1/3-4: the Stokes law sampled on a shell (2D: off)
  bool dense_bed_smoothing = false;  // dense grains at h < 3 d: the law on smoothed fields up to d = 6 h
  std::string drag_linearisation = "auto";  // picard | newton | auto: the drag's slip dependence in a step
  void describe(config::Visitor& v);
};

struct Case {
  int dim = 2;
  std::string title = "grainflow case";
  std::vector<double> gravity{};     // [m/s^2]; empty = (0, -9.81) in 2D, (0, 0, -9.81) in 3D
  std::vector<double> domain_min{}, domain_max{};  // grains must start inside; empty = no check
  PeriodicCase periodic;
  TimeCase time;
  OutputCase output;
  ContactCase contact;
  std::vector<MaterialCase> materials;
  std::vector<FrictionCase> friction;
  std::vector<GrainSetCase> grains;
  std::vector<BoundaryCase> boundaries;
  FluidCase fluid;       // [fluid]: a fluid-only run when fluid.mesh is set (fluid_case.hpp)
  CouplingCase coupling;  // [coupling]: used when the case has grains and fluid.mesh
  std::string source{};  // the file this case was read from (not a key)

  void describe(config::Visitor& v);
  // Cross-key checks (names that must exist, vector lengths that must match dim); throws Error.
  void validate() const;
  std::vector<double> gravity_vector() const;
  // A fixed set's tag (grains[i].tag, or "grains<i>"), and the fixed sets' tags in order of first
  // appearance: fixed group k of the grain system is fixed_tags()[k] (build.cpp, monitors).
  std::string fixed_set_tag(std::size_t i) const;
  std::vector<std::string> fixed_tags() const;
};

// Reads, overrides, and validates a case file.
Case load_case(const std::string& path, const std::vector<std::string>& overrides = {});
Case load_case_text(const std::string& text, const std::string& source, const std::vector<std::string>& overrides = {});
std::string case_reference_markdown();

}  // namespace grainflow::sim
