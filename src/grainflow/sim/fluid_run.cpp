#include "grainflow/sim/fluid_run.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/io/render.hpp"
#include "grainflow/io/vtk.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/mesh/gmsh_io.hpp"
#include "grainflow/sim/build.hpp"
#include "grainflow/sim/fluid_model.hpp"
#include "grainflow/sim/run_loop.hpp"

namespace grainflow::sim {
namespace {

constexpr char fluid_checkpoint_magic[8] = {'G', 'F', 'F', 'L', 'U', 'I', 'D', '1'};

template <int dim>
void write_fluid_vtu(const std::string& path, const FluidModel<dim>& model) {
  io::VtkUnstructuredGrid g = fluid_grid(model);
  g.point_data.add_scalar("drag", model.drag());
  io::write_vtu(path, g);
}

// The fluid of a case as a model of the run loop (run_loop.hpp). The FluidModel is made in build
// (fresh) or prepare_restart (the checkpoint then loads the solver's state).
template <int dim>
class FluidRun final : public RunModel {
 public:
  explicit FluidRun(const Case& c) : case_(c) {}

  int dimension() const override { return dim; }
  std::string label() const override { return std::to_string(dim) + "D fluid"; }
  double time() const override { return model_->solver().time(); }
  bool steady() const override { return case_.fluid.steady; }

  Case build() override {
    model_.emplace(case_);
    if (model_->fields().has_initial_velocity()) solver().set_velocity_field(model_->fields().initial_velocity());
    Case resolved = case_;
    resolved.fluid.mesh = std::filesystem::absolute(model_->mesh_path()).string();
    return resolved;
  }
  void prepare_restart() override { model_.emplace(case_); }

  const char* checkpoint_magic() const override { return fluid_checkpoint_magic; }
  std::string checkpoint_name() const override { return "grainflow fluid"; }
  void save(std::ostream& out) const override { model_->solver().save(out); }
  void load(std::istream& in, const std::string& dir, long output_index) override {
    try {
      solver().load(in);
    } catch (const Error& e) {
      throw Error(e.message(), dir + "/checkpoint.bin", e.hint());
    }
    model_->update_fields(solver().time());  // fields of t at the checkpoint's time
    // The last field file written before the checkpoint: what final.png shows if no step is left to run.
    char name[64];
    std::snprintf(name, sizeof name, "/fluid_%06ld.vtu", output_index - 1);
    last_fields_ = dir + name;
  }

  std::vector<std::string> monitor_columns() const override {
    std::vector<std::string> c{"time",         "step",           "iterations",          "linear_iterations",
                               "factorisations", "backoff_solves", "backoff_solves_left", "change",
                               "divergence_norm", "max_speed",     "assembly_time",       "solve_time",
                               "wall_time"};
    const char* axes = "xyz";
    for (const auto& b : case_.fluid.boundaries) {
      c.push_back("flux_" + b.name);
      for (int a = 0; a < dim; ++a) c.push_back("force_" + b.name + "_" + axes[a]);
      // its moment about the origin (fluid::Solver::torque; about c: T - c x F)
      for (int a = dim == 2 ? 2 : 0; a < 3; ++a) c.push_back("torque_" + b.name + "_" + axes[a]);
    }
    return c;
  }

  void monitor_row(std::vector<double>& row, long step, double wall) const override {
    const auto& s = model_->solver();
    const fluid::StepReport& r = s.last_report();
    double max_speed = 0;
    for (int i = 0; i < model_->mesh().n_nodes(); ++i) max_speed = std::max(max_speed, s.velocity_at_node(i).norm());
    row.assign({s.time(), double(step), double(r.n_iterations), double(r.n_linear_iterations),
                double(r.n_factorisations), double(r.n_backoff_solves), double(r.backoff_solves_left), r.change,
                r.divergence_norm, max_speed, r.assembly_seconds, r.solve_seconds, wall});
    for (const auto& b : case_.fluid.boundaries) {
      row.push_back(s.flux(b.name));
      const Vec<dim> f = s.force(b.name);
      for (int a = 0; a < dim; ++a) row.push_back(f[a]);
      const auto torque = s.torque(b.name, Vec<dim>::Zero());
      for (int a = 0; a < Dim<dim>::n_spin; ++a) row.push_back(torque[a]);
    }
  }

  std::vector<std::string> series_stems() const override { return {"fluid"}; }

  void write_fields(const std::string& dir, long index, std::vector<io::PvdCollection>& series) override {
    char name[64];
    std::snprintf(name, sizeof name, "fluid_%06ld.vtu", index);
    last_fields_ = dir + "/" + name;
    write_fluid_vtu(last_fields_, *model_);
    series[0].add(solver().time(), name);
  }

  std::string step(double dt, long step) override {
    try {
      model_->update_fields(solver().time() + dt);  // the step solves for the state at t + dt
      const fluid::StepReport r = solver().step(dt);
      return std::to_string(r.n_iterations) + " iterations";
    } catch (const DivergenceError& e) {
      char at[96];
      std::snprintf(at, sizeof at, "the fluid solve diverged in step %ld (t = %.6g s to %.6g s): ", step + 1,
                    solver().time(), solver().time() + dt);
      throw DivergenceError(at + e.message(), e.where(), e.hint());  // the solver's remedy (more iterations are none)
    }
  }

  void solve_steady() override {
    const fluid::StepReport r = solver().solve_steady();
    char line[160];
    std::snprintf(line, sizeof line, "  steady solve: %d iterations, change %.3g, divergence norm %.3g", r.n_iterations,
                  r.change, r.divergence_norm);
    log::info(line);
    if (case_.fluid.mode != "stokes" && r.change > case_.fluid.tolerance) {  // Stokes: one linear solve
      std::snprintf(line, sizeof line, "the steady iterations stopped at a change of %.3g > fluid.tolerance = %.3g",
                    r.change, case_.fluid.tolerance);
      log::warning(std::string(line) + "; raise fluid.max_iterations or use linearisation = \"newton\"");
    }
  }

  std::string write_picture(const std::string& png) override {
    char title[160];
    if (case_.fluid.steady)
      std::snprintf(title, sizeof title, "%s   (steady)", case_.title.c_str());
    else
      std::snprintf(title, sizeof title, "%s   t = %.3g s", case_.title.c_str(), model_->solver().time());
    render_fluid_picture(png, last_fields_, title);  // 3D: the mid-plane slice
    return png;
  }

  bool runs_on_mpi_ranks() const override { return true; }  // the PETSc solve is distributed

  ModelState state() override {
    ModelState m;
    if (!model_) return m;
    if constexpr (dim == 2)
      m.fluid_2d = &solver();
    else
      m.fluid_3d = &solver();
    return m;
  }

 private:
  fluid::Solver<dim>& solver() { return model_->solver(); }

  const Case& case_;
  std::optional<FluidModel<dim>> model_;
  std::string last_fields_;
};

template <int dim>
RunSummary run_fluid(const Case& c, const RunSettings& s, bool restart) {
  FluidRun<dim> run(c);
  return run_loop(run, c, s, restart);
}

template <int dim>
std::string check(const Case& c) {
  FluidModel<dim> model(c);
  std::ostringstream s;
  s << "fluid: " << model.mesh().n_nodes() << " nodes, " << model.mesh().n_simplices()
    << (dim == 2 ? " triangles, " : " tetrahedra, ") << c.fluid.boundaries.size() << " boundary conditions";
  return s.str();
}

}  // namespace

std::unique_ptr<RunModel> make_fluid_model(const Case& c) {
  if (c.dim == 2) return std::make_unique<FluidRun<2>>(c);
  return std::make_unique<FluidRun<3>>(c);
}

bool is_fluid_case(const Case& c) { return c.fluid.enabled() && c.grains.empty(); }

RunSummary run_fluid_case(const Case& c, const RunSettings& settings) {
  return c.dim == 2 ? run_fluid<2>(c, settings, false) : run_fluid<3>(c, settings, false);
}

RunSummary restart_fluid_run(const Case& c, const RunSettings& settings) {
  return c.dim == 2 ? run_fluid<2>(c, settings, true) : run_fluid<3>(c, settings, true);
}

std::string check_fluid_case(const Case& c) { return c.dim == 2 ? check<2>(c) : check<3>(c); }

namespace {

// The mid-plane slice of the tetrahedra of a 3D .vtu, seen orthographically along its normal, as a
// 2D scene: the plane is normal to the shortest axis of the mesh's bounding box (z on a tie, so that
// a channel along x is seen from above, x to the right) and passes through the box's centre. Each
// tetrahedron cut by it gives a triangle or a quadrilateral (two triangles) whose corners carry the
// field interpolated linearly along the cut edges, the P1 field on the plane exactly. label gets
// "slice z = 0.205 m".
io::Scene2D mid_plane_slice(const io::VtkUnstructuredGrid& g, const std::vector<double>& values, std::string* label) {
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (std::size_t i = 0; i < g.n_points(); ++i) lo = lo.cwiseMin(g.points[i]), hi = hi.cwiseMax(g.points[i]);
  const Vec3 extent = hi - lo;
  int normal = 2;
  for (int a : {1, 0})
    if (extent[a] < extent[normal] * (1 - 1e-9)) normal = a;
  const int u_axis = normal == 0 ? 1 : 0, v_axis = normal == 2 ? 1 : 2;
  const double c = 0.5 * (lo[normal] + hi[normal]);
  char text[64];
  std::snprintf(text, sizeof text, "slice %c = %.4g m", "xyz"[normal], c);
  *label = text;
  io::Scene2D scene;
  auto add_point = [&](std::size_t i, std::size_t j, double di, double dj) {
    const double t = di / (di - dj);
    const Vec3 x = g.points[i] + t * (g.points[j] - g.points[i]);
    scene.nodes.emplace_back(x[u_axis], x[v_axis]);
    scene.node_values.push_back(values[i] + t * (values[j] - values[i]));
    return scene.nodes.size() - 1;
  };
  for (std::size_t e = 0; e < g.n_cells(); ++e) {
    if (g.types[e] != io::VtkCellType::tetra) continue;
    const std::size_t end = std::size_t(g.offsets[e]);
    std::array<std::size_t, 4> n;
    std::array<double, 4> d;
    for (int a = 0; a < 4; ++a) {
      n[std::size_t(a)] = std::size_t(g.connectivity[end - 4 + std::size_t(a)]);
      d[std::size_t(a)] = g.points[n[std::size_t(a)]][normal] - c;
    }
    std::vector<int> below, above;  // a node on the plane counts as above
    for (int a = 0; a < 4; ++a) (d[std::size_t(a)] < 0 ? below : above).push_back(a);
    if (below.empty() || above.empty()) continue;
    auto cut = [&](int a, int b) {
      return add_point(n[std::size_t(a)], n[std::size_t(b)], d[std::size_t(a)], d[std::size_t(b)]);
    };
    if (below.size() == 2) {  // a quadrilateral: its corners in order around it
      const std::size_t p0 = cut(below[0], above[0]), p1 = cut(below[0], above[1]), p2 = cut(below[1], above[1]),
                        p3 = cut(below[1], above[0]);
      scene.triangles.push_back({p0, p1, p2});
      scene.triangles.push_back({p0, p2, p3});
    } else {
      const std::vector<int>& one = below.size() == 1 ? below : above;
      const std::vector<int>& three = below.size() == 1 ? above : below;
      scene.triangles.push_back({cut(one[0], three[0]), cut(one[0], three[1]), cut(one[0], three[2])});
    }
  }
  return scene;
}

}  // namespace

// The triangles of a 2D .vtu, or the mid-plane slice of a 3D one, coloured by the field (its
// magnitude for vectors), drawn by io's renderer.
void render_fluid_picture(const std::string& png_path, const std::string& vtu_path, const std::string& title,
                          const std::string& field, int width_px) {
  const io::VtkUnstructuredGrid g = io::read_vtu(vtu_path);
  io::Scene2D scene;
  for (std::size_t c = 0; c < g.n_cells(); ++c)
    if (g.types[c] == io::VtkCellType::triangle) {
      const std::size_t end = std::size_t(g.offsets[c]);
      scene.triangles.push_back({std::size_t(g.connectivity[end - 3]), std::size_t(g.connectivity[end - 2]),
                                 std::size_t(g.connectivity[end - 1])});
    }
  std::string slice_label;
  if (!scene.triangles.empty()) {
    scene.nodes.reserve(g.n_points());
    for (std::size_t i = 0; i < g.n_points(); ++i) scene.nodes.emplace_back(g.points[i].x(), g.points[i].y());
    scene.node_values = io::select_field(g.point_data, field);
  } else {
    scene = mid_plane_slice(g, io::select_field(g.point_data, field), &slice_label);
    if (scene.triangles.empty())
      throw Error("no triangles or tetrahedra to draw", vtu_path, "open the .pvd in ParaView");
  }
  io::RenderOptions o;
  o.width_px = width_px;
  o.title = slice_label.empty() ? title : title + "   (" + slice_label + ")";
  o.field_name = field + (field == "velocity" ? " magnitude [m/s]" : "");
  o.margin = 0.02;
  io::write_png(png_path, io::render(scene, o));
}

}  // namespace grainflow::sim
