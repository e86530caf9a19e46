#include "grainflow/sim/fluid_case.hpp"

#include <cmath>

#include "grainflow/core/error.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/expression.hpp"

namespace grainflow::sim {

void FluidBoundaryCase::describe(config::Visitor& v) {
  v.value("name", name, {.doc = "physical group of the mesh (a curve in 2D, a surface in 3D)", .required = true});
  v.choice("type", type, {"wall", "slip", "velocity", "open", "periodic"},
           {.doc = "no-slip wall; slip (no normal velocity, no shear); prescribed velocity; open (traction -p n, "
                   "outflow); periodic (the group `image` copies this one)"});
  v.value("velocity", velocity,
          {.unit = "m/s",
           .doc = "type velocity: the velocity vector (the peak velocity for profile = parabolic), each component a "
                  "number or an expression of x, y, (z,) t, e.g. [\"0.3*sin(pi*t/8)\", 0]",
           .expression = true});
  v.choice("profile", profile, {"uniform", "parabolic"},
           {.doc = "type velocity: uniform, or parabolic across the boundary, 0 at its ends and `velocity` in the "
                   "middle (2D: 4 s (1 - s) along the boundary; 3D: 16 s (1 - s) r (1 - r) over its two longest "
                   "bounding-box axes, a rectangular inlet)"});
  v.value("ramp_time", ramp_time,
          {.unit = "s",
           .doc = "type velocity: raise the velocity from 0 as (1 - cos(pi t / ramp_time)) / 2 up to "
                  "this time; 0 = at full value from the start",
           .min = 0});
  v.value("pressure", pressure, {.unit = "Pa", .doc = "type open: the pressure outside (the traction is -p n)"});
  v.value("backflow_stabilisation", backflow_stabilisation,
          {.doc = "type open: dimensionless factor beta of the backflow stabilisation, the extra traction "
                  "beta rho eps (u.n) u where fluid flows in (u.n < 0; nothing where it flows out). Without it (0) "
                  "inflow through an open boundary can diverge; beta >= 0.5 keeps the boundary from adding kinetic "
                  "energy (Esmaily Moghadam et al. 2011, Comput. Mech. 48)",
           .min = 0});
  v.value("image", image,
          {.doc = "type periodic: the physical group whose nodes are this group's nodes moved by "
                  "`offset`"});
  v.value("offset", offset, {.unit = "m", .doc = "type periodic: translation from this group to `image`"});
}

void FluidRegionCase::describe(config::Visitor& v) {
  v.choice("shape", shape, {"box", "ball"}, {.doc = "an axis-aligned box (min, max) or a ball (centre, radius)"});
  v.value("min", min, {.unit = "m", .doc = "box: lower corner"});
  v.value("max", max, {.unit = "m", .doc = "box: upper corner"});
  v.value("centre", centre, {.unit = "m", .doc = "ball: centre"});
  v.value("radius", radius, {.unit = "m", .doc = "ball: radius", .min = 0});
  v.value("porosity", porosity,
          {.doc = "fluid volume fraction eps at the mesh nodes inside the region",
           .min = 0,
           .min_exclusive = true,
           .max = 1});
  v.value("drag", drag, {.unit = "kg/(m^3 s)", .doc = "drag coefficient gamma inside the region", .min = 0});
}

// Boundaries included, with a tolerance of 1e-9 of the region's size: mesh nodes meant to lie on a
// region's face (gmsh writes 0.8 as 0.7999999999999999) belong to it.
bool FluidRegionCase::contains(const double* x, int dim) const {
  if (shape == "box") {
    for (int a = 0; a < dim; ++a) {
      const double lo = min[std::size_t(a)], hi = max[std::size_t(a)], tol = 1e-9 * (hi - lo);
      if (x[a] < lo - tol || x[a] > hi + tol) return false;
    }
    return true;
  }
  double r2 = 0;
  for (int a = 0; a < dim; ++a) r2 += (x[a] - centre[std::size_t(a)]) * (x[a] - centre[std::size_t(a)]);
  return r2 <= radius * radius * (1 + 2e-9);
}

void FluidPetscCase::describe(config::Visitor& v) {
  v.choice("ksp", ksp, {"gmres", "fgmres", "bcgs", "tfqmr", "richardson"},
           {.doc = "PETSc Krylov method (KSPType); use fgmres when options make the preconditioner vary"});
  v.choice("preconditioner", preconditioner, {"gamg", "fieldsplit", "ilu", "jacobi", "none"},
           {.doc = "gamg: algebraic multigrid on the whole (u, p) system with ILU(0) smoothing, iterations "
                   "independent of the mesh size; fieldsplit: Schur complement of the (velocity | pressure) split "
                   "with one BoomerAMG V-cycle per block (iterations grow with the mesh); ilu: ILU(0), small meshes "
                   "only; jacobi; none"});
  v.value("relative_tolerance", relative_tolerance,
          {.doc = "stop when the residual norm falls below this times that of the right-hand side (the true "
                  "residual for gmres, fgmres and bcgs, which are preconditioned on the right)",
           .min = 0,
           .min_exclusive = true,
           .max = 1});
  v.value("absolute_tolerance", absolute_tolerance,
          {.doc = "stop when the residual norm falls below this", .min = 0});
  v.value("max_iterations", max_iterations,
          {.doc = "most Krylov iterations per solve; more is a divergence error", .min = 1});
  v.value("restart", restart, {.doc = "GMRES restart length", .min = 1});
  v.value("options", options,
          {.doc = "further PETSc options, applied after the keys above, e.g. \"-ksp_monitor "
                  "-fieldsplit_0_pc_type gamg\""});
}

void FluidCase::describe(config::Visitor& v) {
  v.value("mesh", mesh,
          {.doc = "gmsh mesh of the fluid domain: a .msh file (v2 or v4) or a .geo file meshed when "
                  "the run starts; relative to the case file. Empty: no fluid"});
  v.value("mesh_size_factor", mesh_size_factor,
          {.doc = "scales the mesh sizes of a .geo file (gmsh's Mesh.MeshSizeFactor); ignored for .msh",
           .min = 0,
           .min_exclusive = true});
  v.value("density", density, {.unit = "kg/m^3", .doc = "fluid density rho", .min = 0, .min_exclusive = true});
  v.value("viscosity", viscosity, {.unit = "Pa s", .doc = "dynamic viscosity mu", .min = 0, .min_exclusive = true});
  v.choice("mode", mode, {"navier-stokes", "stokes"},
           {.doc = "equations: (volume-averaged) Navier-Stokes, or Stokes (no convection)"});
  v.value("steady", steady, {.doc = "solve for the steady state once (time.dt and time.end are then not used)"});
  v.choice("linearisation", linearisation, {"picard", "newton"},
           {.doc = "how the convection term is linearised in each non-linear iteration"});
  v.choice("time_scheme", time_scheme, {"backward-euler", "bdf2"},
           {.doc = "time discretisation: backward Euler (first order, strongly damping), or BDF2 (second order, "
                   "for oscillating flows such as vortex shedding; its first step is a backward-Euler step)"});
  v.value("max_iterations", max_iterations,
          {.doc = "non-linear iterations per time step (1: one linearised solve per step); for a steady solve the "
                  "most iterations towards the tolerance (at least 2)",
           .min = 1});
  v.value("tolerance", tolerance,
          {.doc = "relative change of (u, p) between iterations that ends them", .min = 0, .min_exclusive = true});
  v.value("supg", supg, {.doc = "streamline-upwind/Petrov-Galerkin stabilisation of convection"});
  v.value("pspg", pspg, {.doc = "pressure-stabilising/Petrov-Galerkin term (equal-order P1-P1 is not inf-sup stable without it)"});
  v.value("lsic", lsic, {.doc = "least-squares incompressibility (grad-div) stabilisation"});
  v.value("symmetric_stress", symmetric_stress,
          {.doc = "viscous term div(eps mu (grad u + grad u^T)) instead of div(eps mu grad u)"});
  v.choice("linear_solver", linear_solver, {"umfpack", "petsc"},
           {.doc = "linear solver: sparse direct LU (UMFPACK), or a PETSc Krylov method and preconditioner "
                   "([fluid.petsc]; builds with PETSc only) for large 3D meshes"});
  v.value("reuse_factorisation", reuse_factorisation,
          {.doc = "umfpack: keep the last LU factorisation and solve each new matrix by GMRES preconditioned with "
                  "it, to a relative residual of 1e-12, refactorising when GMRES needs more than half of "
                  "reuse_max_iterations (or would need more than all of them) and after each checkpoint; much "
                  "cheaper when the matrix changes little from step to step (coupled runs; docs/fluid.md). Where it "
                  "changes too much (resolved grains that move), GMRES gives up and, after 3 such solves in a row, "
                  "the solver backs off: 4 direct solves, then one tries reuse again, backing off for twice as long "
                  "(up to 32) while it fails (keys reuse_backoff_after, _first, _max). Changes results at the 1e-12 level, which a chaotic run amplifies; "
                  "false: a fresh factorisation for every solve. No "
                  "effect with linear_solver = \"petsc\" (an iterative solver, nothing to reuse)"});
  v.value("reuse_max_iterations", reuse_max_iterations,
          {.doc = "with reuse_factorisation: most GMRES iterations of one solve before it is redone with a fresh "
                  "factorisation",
           .min = 1});
  v.value("reuse_backoff_after", reuse_backoff_after,
          {.doc = "with reuse_factorisation: solves in a row whose GMRES gave up (each redone with a fresh "
                  "factorisation) after which the solver backs off, making the next reuse_backoff_first solves "
                  "direct; 0: never back off. monitors.csv column backoff_solves_left (fluid_backoff_solves_left "
                  "in a coupled run) counts the direct solves left",
           .min = 0});
  v.value("reuse_backoff_first", reuse_backoff_first,
          {.doc = "with reuse_factorisation: direct solves of the first back-off; after it one solve tries the kept "
                  "factorisation again, and if that fails too the solver backs off for twice as many",
           .min = 1});
  v.value("reuse_backoff_max", reuse_backoff_max,
          {.doc = "with reuse_factorisation: the longest back-off (direct solves), at least reuse_backoff_first",
           .min = 1});
  v.sub("petsc", petsc, "Krylov method and preconditioner when fluid.linear_solver = \"petsc\" (docs/performance.md).");
  v.value("porosity", porosity,
          {.doc = "fluid volume fraction eps (1 = clear fluid) outside [[fluid.regions]]: a number or an expression "
                  "of x, y, (z,) t such as \"1 - 0.4*exp(-((x - 0.5)^2 + y^2)/0.01)\", in (0, 1] at every node",
           .min = 0,
           .min_exclusive = true,
           .max = 1,
           .expression = true});
  v.value("drag", drag,
          {.unit = "kg/(m^3 s)",
           .doc = "volume drag coefficient gamma (force gamma (v - u) per volume, v = solid_velocity) outside "
                  "[[fluid.regions]]: a number or an expression of x, y, (z,) t, >= 0 at every node",
           .min = 0,
           .expression = true});
  v.value("solid_velocity", solid_velocity,
          {.unit = "m/s",
           .doc = "velocity v of the solid phase, numbers or expressions of x, y, (z,) t per component: the drag "
                  "pulls the fluid towards it and the solid volume flux (1 - eps) v enters the continuity "
                  "equation; empty = a solid at rest",
           .expression = true});
  v.value("body_force", body_force,
          {.unit = "N/m^3",
           .doc = "force per volume f on the fluid (besides eps rho gravity), numbers or expressions of x, y, (z,) "
                  "t per component; empty = none",
           .expression = true});
  v.value("initial_velocity", initial_velocity,
          {.unit = "m/s",
           .doc = "initial velocity, numbers or expressions of x, y, (z) per component; empty = at rest",
           .expression = true});
  v.array("regions", regions,
          "Regions of the fluid mesh with their own porosity and drag (a porous obstacle, a filter); a node takes the "
          "values of the last region that contains it.");
  v.array("boundaries", boundaries,
          "Fluid boundary conditions by physical group. Where groups meet at a node, a prescribed velocity (wall, "
          "velocity) wins over slip, slip over open; on one facet, an open group and another condition, or a velocity "
          "and a wall or another velocity, are an error, except a velocity of the constant zero (numbers, or "
          "expressions of neither position nor time, that give 0) with a wall or another such velocity (they "
          "agree). A group without a condition is a no-slip wall.");
}

namespace {
[[noreturn]] void fail(const Case& c, const std::string& key, const std::string& what, const std::string& hint = {}) {
  throw Error("key " + key + " " + what, c.source, hint);
}
template <class T>
void check_length(const Case& c, const std::string& key, const std::vector<T>& x, bool allow_empty) {
  if (x.empty() && allow_empty) return;
  if (x.size() != std::size_t(c.dim))
    fail(c, key,
         "must have " + std::to_string(c.dim) + " entries (dim = " + std::to_string(c.dim) + "), it has " +
             std::to_string(x.size()));
}
}  // namespace

void FluidCase::validate(const Case& c) const {
  if (!enabled()) {
    if (!boundaries.empty() || !regions.empty())
      fail(c, "fluid.mesh", "is not set, but [fluid] has boundaries or regions", "name the fluid's gmsh mesh");
    return;
  }
  if (c.grains.empty() && !c.boundaries.empty())
    fail(c, "fluid.mesh",
         "is set in a case with grain boundaries but no grains: [[boundaries]] are walls for grains",
         "add [[grains]] for a coupled run (docs/coupling.md), or remove the [[boundaries]] for a fluid-only run");
  // Fields: lengths, then every expression compiled once, so that `check` finds the errors.
  check_length(c, "fluid.initial_velocity", initial_velocity, true);
  check_length(c, "fluid.solid_velocity", solid_velocity, true);
  check_length(c, "fluid.body_force", body_force, true);
  const auto where = [&c](const std::string& key) { return c.source + ": key " + key; };
  Expression(porosity, where("fluid.porosity"), c.dim);
  Expression(drag, where("fluid.drag"), c.dim);
  VectorExpression(solid_velocity, where("fluid.solid_velocity"), c.dim);
  VectorExpression(body_force, where("fluid.body_force"), c.dim);
  const VectorExpression initial(initial_velocity, where("fluid.initial_velocity"), c.dim);
  if (initial.depends_on_time())
    fail(c, "fluid.initial_velocity", "must not depend on t (it is the velocity at the start)");
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const auto& r = regions[i];
    const std::string k = "fluid.regions[" + std::to_string(i) + "].";
    if (r.shape == "box") {
      check_length(c, k + "min", r.min, false);
      check_length(c, k + "max", r.max, false);
      for (std::size_t a = 0; a < r.min.size(); ++a)
        if (!(r.max[a] > r.min[a])) fail(c, k + "max", "must be larger than min on every axis");
    } else {
      check_length(c, k + "centre", r.centre, false);
      if (!(r.radius > 0)) fail(c, k + "radius", "must be positive for a ball");
    }
  }
  for (std::size_t i = 0; i < boundaries.size(); ++i) {
    const auto& b = boundaries[i];
    const std::string k = "fluid.boundaries[" + std::to_string(i) + "].";
    for (std::size_t j = 0; j < i; ++j)
      if (boundaries[j].name == b.name)
        fail(c, k + "name", "\"" + b.name + "\" has a condition already (fluid.boundaries[" + std::to_string(j) + "])");
    if (b.type == "velocity") {
      check_length(c, k + "velocity", b.velocity, false);
      VectorExpression(b.velocity, where(k + "velocity"), c.dim);
    } else if (!b.velocity.empty()) {
      fail(c, k + "velocity", "is only used with type = \"velocity\" (this boundary is " + b.type + ")");
    }
    if (b.type != "velocity" && (b.profile != "uniform" || b.ramp_time > 0))
      fail(c, k + "profile", "and ramp_time are only used with type = \"velocity\"");
    if (b.type != "open" && b.pressure != 0)
      fail(c, k + "pressure", "is only used with type = \"open\" (this boundary is " + b.type + ")");
    if (b.type != "open" && b.backflow_stabilisation != 1)
      fail(c, k + "backflow_stabilisation", "is only used with type = \"open\" (this boundary is " + b.type + ")");
    if (b.type == "periodic") {
      if (b.image.empty()) fail(c, k + "image", "must name the periodic partner group for type = \"periodic\"");
      if (b.image == b.name) fail(c, k + "image", "must differ from name");
      check_length(c, k + "offset", b.offset, false);
    } else if (!b.image.empty() || !b.offset.empty()) {
      fail(c, k + "image", "and offset are only used with type = \"periodic\"");
    }
  }
  if (reuse_backoff_max < reuse_backoff_first)
    fail(c, "fluid.reuse_backoff_max",
         "must be at least fluid.reuse_backoff_first (" + std::to_string(reuse_backoff_max) + " < " +
             std::to_string(reuse_backoff_first) + ")");
  if (steady && mode == "navier-stokes" && max_iterations < 2)
    fail(c, "fluid.max_iterations",
         "must be at least 2 for a steady Navier-Stokes solve (it is " + std::to_string(max_iterations) + ")",
         "e.g. max_iterations = 30 with linearisation = \"newton\"");
}

}  // namespace grainflow::sim
