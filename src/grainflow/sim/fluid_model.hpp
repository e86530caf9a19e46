#pragma once
// The fluid of a case (the [fluid] table, fluid_case.hpp) made ready to step: its gmsh mesh and a
// fluid::Solver with the case's parameters, boundary conditions, porosity and drag fields. Shared by
// the fluid-only run (fluid_run.cpp) and the coupled run (coupled_run.cpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <functional>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/io/vtk.hpp"
#include "grainflow/mesh/gmsh_io.hpp"
#include "grainflow/sim/build.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/fluid_fields.hpp"

namespace grainflow::sim {

template <int dim>
Vec<dim> vec_of(const std::vector<double>& x) {
  Vec<dim> v = Vec<dim>::Zero();
  for (int a = 0; a < dim && std::size_t(a) < x.size(); ++a) v[a] = x[std::size_t(a)];
  return v;
}

// The fluid of a case: its mesh, and a solver with the case's parameters, boundary conditions,
// porosity and drag. Not movable: the solver points to the mesh.
template <int dim>
class FluidModel {
 public:
  using Point = Vec<dim>;

  explicit FluidModel(const Case& c) : case_(c) {
    read_mesh();
    fields_ = std::make_unique<FluidFields<dim>>(case_, mesh_);
    make_solver();
    set_boundary_conditions();
    set_fields();
    try {
      solver_->setup();  // periodic partners are matched here
    } catch (const Error& e) {
      throw Error(e.message(), where("fluid.boundaries") + " (" + e.where() + ")", e.hint());
    }
  }
  FluidModel(const FluidModel&) = delete;
  FluidModel& operator=(const FluidModel&) = delete;

  const mesh::Mesh<dim>& mesh() const { return mesh_; }
  fluid::Solver<dim>& solver() { return *solver_; }
  const fluid::Solver<dim>& solver() const { return *solver_; }
  const std::vector<double>& drag() const { return fields_->drag(); }
  const FluidFields<dim>& fields() const { return *fields_; }
  // Sets the fields that depend on t (expressions of t in the case) to their values at time t.
  void update_fields(double t) {
    if (fields_->depend_on_time()) fields_->apply(*solver_, t);
  }
  std::string mesh_path() const { return resolve_relative(case_.source, case_.fluid.mesh); }

 private:
  std::string where(const std::string& key) const { return case_.source + ": key " + key; }

  void read_mesh() {
    const std::string path = mesh_path();
    try {
      const bool geo = std::filesystem::path(path).extension() == ".geo";
      mesh_ = geo ? mesh::mesh_geo<dim>(path, case_.fluid.mesh_size_factor) : mesh::read_gmsh<dim>(path);
    } catch (const Error& e) {
      throw Error(e.message(), e.where().empty() ? where("fluid.mesh") : e.where() + " (" + where("fluid.mesh") + ")",
                  e.hint());
    }
    log::info("  fluid mesh " + path + ": " + std::to_string(mesh_.n_nodes()) + " nodes, " +
              std::to_string(mesh_.n_simplices()) + (dim == 2 ? " triangles" : " tetrahedra"));
  }

  void make_solver() {
    const FluidCase& f = case_.fluid;
    fluid::Parameters<dim> p;
    p.density = f.density;
    p.viscosity = f.viscosity;
    p.gravity = vec_of<dim>(case_.gravity_vector());
    p.stokes = f.mode == "stokes";
    p.steady = f.steady;
    p.symmetric_stress = f.symmetric_stress;
    p.linearisation = f.linearisation == "newton" ? fluid::Linearisation::newton : fluid::Linearisation::picard;
    p.max_iterations = f.max_iterations;
    p.time_scheme = f.time_scheme == "bdf2" ? fluid::TimeScheme::bdf2 : fluid::TimeScheme::backward_euler;
    p.tolerance = f.tolerance;
    p.supg = f.supg;
    p.pspg = f.pspg;
    p.lsic = f.lsic;
    p.reuse_factorisation = f.reuse_factorisation;
    p.reuse_max_iterations = f.reuse_max_iterations;
    p.reuse_backoff_after = f.reuse_backoff_after;
    p.reuse_backoff_first = f.reuse_backoff_first;
    p.reuse_backoff_max = f.reuse_backoff_max;
    solver_ = std::make_unique<fluid::Solver<dim>>(mesh_, p, make_linear_solver());
  }

  std::unique_ptr<fluid::LinearSolver> make_linear_solver() const {
    const FluidCase& f = case_.fluid;
    fluid::LinearSolverOptions o;
    o.solver = f.linear_solver;
    o.ksp = f.petsc.ksp;
    o.preconditioner = f.petsc.preconditioner;
    o.relative_tolerance = f.petsc.relative_tolerance;
    o.absolute_tolerance = f.petsc.absolute_tolerance;
    o.max_iterations = f.petsc.max_iterations;
    o.restart = f.petsc.restart;
    o.options = f.petsc.options;
    try {
      return fluid::make_linear_solver(o, dim);
    } catch (const Error& e) {
      const bool key = e.where().starts_with("fluid.");  // else a PETSc call: name the solver's key
      throw Error(e.message(), where(key ? e.where() : "fluid.linear_solver"), e.hint());
    }
  }

  // 2D: 4 s (1 - s) with s the position along the boundary; 3D: the product over the two longest
  // axes of the boundary's bounding box. The boundary is assumed straight (planar).
  std::function<double(const Point&)> parabolic_profile(const std::string& name) const {
    Point lo = Point::Constant(1e300), hi = Point::Constant(-1e300);
    for (int i : mesh_.nodes_of(name)) {
      lo = lo.cwiseMin(mesh_.nodes()[std::size_t(i)]);
      hi = hi.cwiseMax(mesh_.nodes()[std::size_t(i)]);
    }
    const Point extent = hi - lo;
    std::array<int, dim> axes;
    for (int a = 0; a < dim; ++a) axes[std::size_t(a)] = a;
    std::sort(axes.begin(), axes.end(), [&](int a, int b) { return extent[a] > extent[b]; });
    const int n_axes = dim - 1;
    return [=](const Point& x) {
      double f = 1;
      for (int k = 0; k < n_axes; ++k) {
        const int a = axes[std::size_t(k)];
        const double s = std::clamp((x[a] - lo[a]) / extent[a], 0.0, 1.0);
        f *= 4 * s * (1 - s);
      }
      return f;
    };
  }

  void set_boundary_conditions() {
    auto& s = *solver_;
    std::set<std::string> named;
    const auto& boundaries = case_.fluid.boundaries;
    for (std::size_t i = 0; i < boundaries.size(); ++i) {
      const auto& b = boundaries[i];
      const std::string key = "fluid.boundaries[" + std::to_string(i) + "]";
      try {
        if (!mesh_.has_physical_name(b.name)) mesh_.physical_tag(b.name);  // throws, listing the names
        named.insert(b.name);
        if (b.type == "wall") {
          s.set_wall(b.name);
        } else if (b.type == "slip") {
          s.set_slip(b.name);
        } else if (b.type == "open") {
          s.set_open(b.name, b.pressure);
          s.set_backflow_stabilisation(b.name, b.backflow_stabilisation);
        } else if (b.type == "periodic") {
          if (!mesh_.has_physical_name(b.image)) mesh_.physical_tag(b.image);
          named.insert(b.image);
          s.set_periodic(b.name, b.image, vec_of<dim>(b.offset));
        } else if (fields_->boundary_velocity_is_zero(i)) {  // velocity 0: may share a wall's facets
          s.set_velocity(b.name, Point(Point::Zero()));
        } else {  // velocity
          std::function<double(const Point&)> shape = [](const Point&) { return 1.0; };
          if (b.profile == "parabolic") shape = parabolic_profile(b.name);
          s.set_velocity(b.name, fields_->boundary_velocity(i, std::move(shape)));
        }
      } catch (const Error& e) {
        throw Error(e.message(), where(key + ".name"),
                    e.hint().empty() ? "use a physical group of the mesh" : e.hint());
      }
    }
    // Groups of boundary facets without a condition are no-slip walls.
    std::set<int> facet_tags(mesh_.facet_tags().begin(), mesh_.facet_tags().end());
    for (const auto& [tag, name] : mesh_.physical_names())
      if (facet_tags.count(tag) && !named.count(name)) {
        log::info("  fluid boundary \"" + name + "\": no condition in [[fluid.boundaries]], a no-slip wall");
        s.set_wall(name);
      }
  }

  // Porosity, drag, solid velocity and body force at t = 0 (fluid_fields.hpp).
  void set_fields() { fields_->apply(*solver_, 0.0); }

  const Case& case_;
  mesh::Mesh<dim> mesh_;
  std::unique_ptr<FluidFields<dim>> fields_;
  std::unique_ptr<fluid::Solver<dim>> solver_;
};

// The mesh and the solver's state (velocity, pressure, porosity) and the case's drag field as VTK
// point data; callers add their own arrays before writing.
template <int dim>
io::VtkUnstructuredGrid fluid_grid(const FluidModel<dim>& model) {
  const auto& m = model.mesh();
  const auto& s = model.solver();
  io::VtkUnstructuredGrid g;
  g.set_points(std::span<const Vec<dim>>(m.nodes()));
  std::vector<std::int32_t> cells;
  cells.reserve(std::size_t(m.n_simplices() * (dim + 1)));
  for (const auto& t : m.simplices()) cells.insert(cells.end(), t.begin(), t.end());
  g.add_cells(dim == 2 ? io::VtkCellType::triangle : io::VtkCellType::tetra, cells);
  g.point_data.add_vector("velocity", s.velocity(), dim);
  g.point_data.add_scalar("pressure", s.pressure());
  g.point_data.add_scalar("porosity", s.porosity());
  return g;
}

}  // namespace grainflow::sim
