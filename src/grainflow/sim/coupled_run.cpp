#include "grainflow/sim/coupled_run.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <optional>
#include <sstream>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/coupling/centroid_transfer.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/io/vtk.hpp"
#include "grainflow/mesh/point_locator.hpp"
#include "grainflow/sim/build.hpp"
#include "grainflow/sim/fluid_model.hpp"
#include "grainflow/sim/grain_model.hpp"
#include "grainflow/sim/output.hpp"

namespace grainflow::sim {
namespace {

constexpr char coupled_checkpoint_magic[8] = {'G', 'F', 'C', 'O', 'U', 'P', 'L', '1'};

std::string indexed(const char* stem, long index, const char* extension) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%s_%06ld.%s", stem, index, extension);
  return buffer;
}

coupling::CoupledParameters coupled_parameters(const CouplingCase& c) {
  coupling::CoupledParameters p;
  p.drag = coupling::drag_law_from_name(c.drag, "coupling.drag");
  p.porosity = c.porosity == "ocm" ? coupling::PorosityMethod::overlap : coupling::PorosityMethod::centroid;
  p.max_solid_fraction = c.max_solid_fraction;
  p.implicit_grain_drag = c.implicit_grain_drag;
  p.implicit_pressure = c.implicit_pressure;
  p.resolved_penalty = c.resolved_penalty;
  p.shell_sampled_drag = c.shell_sampled_drag;
  p.dense_bed_smoothing = c.dense_bed_smoothing;
  p.drag_linearisation = c.drag_linearisation == "newton" ? coupling::DragLinearisation::newton
                         : c.drag_linearisation == "auto" ? coupling::DragLinearisation::automatic
                                                          : coupling::DragLinearisation::picard;
  p.scheme = c.scheme == "predictor_corrector" ? coupling::CouplingScheme::predictor_corrector
                                               : coupling::CouplingScheme::staggered;
  return p;
}

// Whether the coupling takes grains wider than their elements: OCM with the staggered scheme
// (CoupledStepper::check_resolved_grains refuses them otherwise).
bool takes_resolved_grains(const Case& c) {
  const coupling::CoupledParameters p = coupled_parameters(c.coupling);
  return p.porosity == coupling::PorosityMethod::overlap && p.scheme != coupling::CouplingScheme::predictor_corrector;
}

// A step's refusal of grains wider than their elements (CoupledStepper::check_resolved_grains: its GrainError's where
// is the key refused, coupling.porosity or coupling.scheme), which a plain restart from a checkpoint would meet again.
bool refuses_resolved_grains(const grains::GrainError& e) {
  return e.where() == "coupling.porosity" || e.where() == "coupling.scheme";
}

// The restart of the run in dir that takes grains wider than their elements where case c does not, as the refusals
// of such grains name it, at a restart's load (CoupledRun::check_restart) and during a run (continuing_restart):
// "`grainflow restart DIR --set coupling.porosity=ocm` continues" (with --set coupling.scheme=staggered from the
// predictor-corrector), `from` and why.
std::string ocm_staggered_restart(const std::string& dir, const Case& c, const std::string& from) {
  const coupling::CoupledParameters p = coupled_parameters(c.coupling);
  std::string sets;
  if (p.porosity != coupling::PorosityMethod::overlap) sets += " --set coupling.porosity=ocm";
  if (p.scheme == coupling::CouplingScheme::predictor_corrector) sets += " --set coupling.scheme=staggered";
  return "`grainflow restart " + dir + sets + "` continues" + from +
         " (OCM with the staggered scheme takes grains wider than their elements)";
}

template <int dim>
double grain_volume(double r) {
  return dim == 2 ? std::numbers::pi * r * r : 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// Grains, fluid and the coupled stepper of a case as a model of the run loop. The fluid is made in
// build (fresh) or prepare_restart; the stepper once both states are there.
template <int dim>
class CoupledRun final : public RunModel {
 public:
  using Point = Vec<dim>;

  explicit CoupledRun(const Case& c) : case_(c) {}

  int dimension() const override { return dim; }
  std::string label() const override { return std::to_string(dim) + "D grains in a fluid"; }
  double time() const override { return system_.time; }

  Case build() override {
    // With periodic fluid pairs the fills keep clear of the images in the grains' box, the fluid's
    // (coupled_periodic_box, from the mesh): the fluid is read first. Without, the order of before.
    if (periodic_pairs()) {
      fluid_.emplace(case_);
      const auto& m = fluid_->mesh();
      const grains::PeriodicBox<dim> box = coupled_periodic_box<dim>(case_, m.lower(), m.upper());
      names_ = build_system(case_, system_, box);
    } else {
      names_ = build_system(case_, system_);
      fluid_.emplace(case_);
    }
    check_fluid_fields();
    set_fluid_periodic_box();
    check_grains_in_fluid();
    hydrostatic_pressure();
    make_stepper();
    // the porosity at t = 0 (what the output shows; the first step computes it again), as a step makes it
    report_ = stepper_->update_porosity();
    // grains wider than their elements where the porosity method or the scheme cannot take them: refused now
    // from the stencils update_porosity built (before any output, and by `grainflow check`), as step 1 would
    // (a step still refuses grains that come into finer elements later)
    try {
      stepper_->check_resolved_grains();
    } catch (const grains::GrainError& e) {
      throw setup_refusal(case_, names_, system_, e, "at t = 0 s (before step 1): ");
    }
    initial_solid_flux_ = stepper_->solid_flux();
    if (report_.n_porosity_clamps > 0) warn_clamps(report_.n_porosity_clamps, report_.max_solid_fraction, 0.0);
    Case resolved = with_absolute_grain_paths(case_);
    resolved.fluid.mesh = std::filesystem::absolute(fluid_->mesh_path()).string();
    return resolved;
  }
  void prepare_restart() override {
    fluid_.emplace(case_);
    check_fluid_fields();
  }

  const char* checkpoint_magic() const override { return coupled_checkpoint_magic; }
  std::string checkpoint_name() const override { return "grainflow coupled"; }
  void save(std::ostream& out) const override {
    system_.save(out);
    fluid_->solver().save(out);
  }
  void load(std::istream& in, const std::string& dir, long output_index) override {
    try {
      system_.load(in);
      system_.parameters = solver_parameters(case_.contact);
      set_fixed_motions(case_, system_);  // not in the checkpoint (build.hpp)
      fluid_->solver().load(in);
    } catch (const Error& e) {
      throw Error(e.message(), dir + "/checkpoint.bin", e.hint());
    }
    set_fluid_periodic_box(false);  // (not the initial-overlap checks)
    names_from_case_ = true;
    const mesh::PointLocator<dim> locator(fluid_->mesh());
    nodal_volume_ = coupling::CentroidTransfer<dim>(fluid_->mesh(), locator).nodal_volume();
    make_stepper();
    // The files of the last output before the checkpoint: what final.png shows if no step is left.
    last_fields_ = {dir + "/" + indexed("grains", output_index - 1, "vtp"),
                    dir + "/" + indexed("boundaries", output_index - 1, "vtp"),
                    dir + "/" + indexed("fluid", output_index - 1, "vtu")};
  }
  // Grains wider than their elements at the checkpoint's positions where the case restarted with takes PCM or
  // the predictor-corrector (a --set switching to them, or a grain come into finer elements in the last step):
  // refused now, before anything in dir is written, with the refusal of a fresh build at t = 0 (the same
  // check_resolved_grains on the stencils of update_porosity, at the loaded positions), which the restart's first
  // step would throw. The stepper is made again afterwards (the first step locates the grains without a hint, as
  // before) and the fluid's porosity and solid flux are put back: a restart that passes runs bit for bit as it did
  // without the check. Nothing to do with OCM and the staggered scheme.
  void check_restart(const std::string& dir, long step, const Case& checkpoint_case) override {
    if (takes_resolved_grains(case_)) return;
    auto& fluid = fluid_->solver();
    std::vector<double> porosity = fluid.porosity(), solid_flux = fluid.solid_flux();
    try {
      stepper_->update_porosity();  // (its own refusals, of periodic images, are step 1's too: named alike)
      stepper_->check_resolved_grains();
    } catch (const grains::GrainError& e) {
      char when[128];
      std::snprintf(when, sizeof when, "at t = %.6g s (the restart's checkpoint, before step %ld): ", system_.time,
                    step + 1);
      const Error refused = setup_refusal(case_, names(), system_, e, when, GrainAt::now);
      // The checkpoint's case (dir/case.toml, as it was: nothing is written) takes the grains when it is OCM and
      // staggered: then this restart's --set is what is refused, and the restart without it continues. Else (a
      // grain come into finer elements in the last step) the restart that switches to OCM and staggered does.
      std::string hint = refused.hint() + "; the restart wrote nothing in " + dir;
      if (takes_resolved_grains(checkpoint_case)) {
        hint += ": `grainflow restart " + dir + "` without this --set continues with the case of its checkpoint (" +
                dir + "/case.toml)";
      } else {
        hint += ": " + ocm_staggered_restart(dir, case_, "");
      }
      throw Error(refused.message(), refused.where(), hint);
    }
    fluid.set_porosity(std::move(porosity));
    fluid.set_solid_flux(std::move(solid_flux));
    make_stepper();
  }

  // A step refused for a grain come into elements finer than itself, with a case of its checkpoint that refuses
  // such grains: the plain restart would be refused again (at load, check_restart, where the checkpoint holds the
  // grain there, else in that step): the restart switching to OCM and staggered, with check_restart's words.
  std::string continuing_restart(const std::string& dir, const Case& checkpoint_case) const override {
    if (!refused_resolved_ || takes_resolved_grains(checkpoint_case)) return {};
    return ocm_staggered_restart(dir, checkpoint_case, " from the last checkpoint");
  }

  std::vector<std::string> monitor_columns() const override {
    std::vector<std::string> c = grain_monitor_columns(system_, fixed_tags_);
    for (const char* name : {"fluid_iterations", "fluid_linear_iterations", "fluid_factorisations",
                             "fluid_backoff_solves", "fluid_backoff_solves_left", "fluid_change", "divergence_norm",
                             "max_fluid_speed", "fluid_assembly_time", "fluid_solve_time"})
      c.push_back(name);
    const char* axes = "xyz";
    for (const auto& b : case_.fluid.boundaries) {
      c.push_back("flux_" + b.name);
      for (int a = 0; a < dim; ++a) c.push_back("fluid_force_" + b.name + "_" + axes[a]);
      // its moment about the origin (fluid::Solver::torque; about c: T - c x F)
      for (int a = dim == 2 ? 2 : 0; a < 3; ++a) c.push_back("fluid_torque_" + b.name + "_" + axes[a]);
    }
    // The fluid's force and torque on each fixed set (CoupledStepper::fixed_fluid_force), named as
    // the contacts' force_<tag>_* columns (a tag may not be a fluid boundary's name: Case::validate).
    for (const auto& tag : fixed_tags_) {
      for (int a = 0; a < dim; ++a) c.push_back("fluid_force_" + tag + "_" + axes[a]);
      for (int a = dim == 2 ? 2 : 0; a < 3; ++a) c.push_back("fluid_torque_" + tag + "_" + axes[a]);
    }
    for (const char* name :
         {"porosity_clamps", "max_solid_fraction", "grains_outside_mesh", "outside_drag_validity",
          "max_implicit_factor", "explicit_unstable", "max_divergence", "fluid_volume", "grain_volume", "volume_error",
          "dense_smoothed_grains", "smoothing_passes"})
      c.push_back(name);
    return c;
  }

  void monitor_row(std::vector<double>& row, long step, double wall) const override {
    const coupling::CoupledReport& r = report_;
    row.clear();
    grain_monitor_row(row, system_, r.grains, step, wall, fixed_tags_);
    const auto& s = fluid_->solver();
    double max_speed = 0;
    for (int i = 0; i < fluid_->mesh().n_nodes(); ++i) max_speed = std::max(max_speed, s.velocity_at_node(i).norm());
    row.insert(row.end(), {double(r.fluid.n_iterations), double(r.fluid.n_linear_iterations),
                           double(r.fluid.n_factorisations), double(r.fluid.n_backoff_solves),
                           double(r.fluid.backoff_solves_left), r.fluid.change, r.fluid.divergence_norm, max_speed,
                           r.fluid.assembly_seconds, r.fluid.solve_seconds});
    for (const auto& b : case_.fluid.boundaries) {
      row.push_back(s.flux(b.name));
      const Point f = s.force(b.name);
      for (int a = 0; a < dim; ++a) row.push_back(f[a]);
      const auto torque = s.torque(b.name, Point::Zero());
      for (int a = 0; a < Dim<dim>::n_spin; ++a) row.push_back(torque[a]);
    }
    for (std::size_t k = 0; k < fixed_tags_.size(); ++k) {  // before the first step: none yet
      const bool has = stepper_ && k < stepper_->fixed_fluid_force().size();
      const Point no_force = Point::Zero();
      const typename Dim<dim>::Spin no_torque = Dim<dim>::Spin::Zero();
      const Point& force = has ? stepper_->fixed_fluid_force()[k] : no_force;
      const auto& torque = has ? stepper_->fixed_fluid_torque()[k] : no_torque;
      for (int a = 0; a < dim; ++a) row.push_back(force[a]);
      for (int a = 0; a < Dim<dim>::n_spin; ++a) row.push_back(torque[a]);
    }
    // Volume balance of the porosity the fluid holds (that of the last step, or of update_porosity at
    // t = 0) against the grain volume the step put into it (the penalised part of a resolved grain and
    // a shell-sampled grain are plain fluid there, CoupledReport::porosity_grain_volume); grain_volume
    // is the grains' whole volume.
    double fluid_volume = 0, mesh_volume = 0, solid_volume = 0;
    for (std::size_t i = 0; i < nodal_volume_.size(); ++i) {
      fluid_volume += s.porosity()[i] * nodal_volume_[i];
      mesh_volume += nodal_volume_[i];
    }
    for (double radius : system_.particles.radius) solid_volume += grain_volume<dim>(radius);
    row.insert(row.end(),
               {double(r.n_porosity_clamps), r.max_solid_fraction, double(r.n_outside_mesh),
                double(r.n_outside_validity), r.max_implicit_factor, double(r.n_explicit_unstable), r.max_divergence,
                fluid_volume, solid_volume, (fluid_volume + r.porosity_grain_volume - mesh_volume) / mesh_volume,
                double(r.n_dense_smoothed), double(r.smoothing_steps)});
  }

  std::vector<std::string> series_stems() const override { return {"grains", "contacts", "boundaries", "fluid"}; }

  void write_fields(const std::string& dir, long index, std::vector<io::PvdCollection>& series) override {
    const std::string g = indexed("grains", index, "vtp"), c = indexed("contacts", index, "vtp"),
                      b = indexed("boundaries", index, "vtp"), f = indexed("fluid", index, "vtu");
    const std::size_t n = system_.n_particles(), n_nodes = std::size_t(fluid_->mesh().n_nodes());
    const bool stepped = stepper_ && stepper_->fluid_force().size() == n;
    const std::vector<Point> no_force(stepped ? 0 : n, Point::Zero());
    write_grains_vtp<dim>(dir + "/" + g, system_, stepped ? stepper_->fluid_force() : no_force);
    if (case_.output.contacts) write_contacts_vtp(dir + "/" + c, system_);
    write_boundaries_vtp(dir + "/" + b, system_);
    io::VtkUnstructuredGrid grid = fluid_grid(*fluid_);
    const bool has_drag = stepped && stepper_->drag_coefficient().size() == n_nodes;
    grid.point_data.add_vector("solid_flux", has_drag ? stepper_->solid_flux() : initial_solid_flux_, dim);
    grid.point_data.add_scalar("drag_coefficient",
                               has_drag ? stepper_->drag_coefficient() : std::vector<double>(n_nodes, 0.0));
    io::write_vtu(dir + "/" + f, grid);
    series[0].add(system_.time, g);
    if (case_.output.contacts) series[1].add(system_.time, c);
    series[2].add(system_.time, b);
    series[3].add(system_.time, f);
    last_fields_ = {dir + "/" + g, dir + "/" + b, dir + "/" + f};
  }

  std::string step(double dt, long step) override {
    start_due_motions(case_, system_, dt);
    const double t = system_.time;
    refused_resolved_ = false;
    try {
      report_ = stepper_->step(dt);
    } catch (const grains::GrainError& e) {  // the grains' or the coupling's, named by its [[grains]] entry and CSV row
      refused_resolved_ = refuses_resolved_grains(e);
      throw run_refusal(case_, names(), system_, e, step, t, dt);
    } catch (const grains::GrainDivergenceError& e) {  // the grains', not the fluid's (the grains stay at t)
      throw run_divergence(case_, names(), system_, e, step, t, dt);
    } catch (const DivergenceError& e) {
      char at[128];
      std::snprintf(at, sizeof at, "the fluid solve diverged in step %ld (t = %.6g s to %.6g s): ", step + 1,
                    system_.time, system_.time + dt);
      throw DivergenceError(at + e.message(), e.where(),
                            "nothing of the failed step was written (grains and fluid stay at t = " +
                                std::to_string(system_.time) + " s)" + (e.hint().empty() ? "" : "; " + e.hint()));
    }
    warn_once(step);
    return std::to_string(report_.grains.n_contacts) + " contacts, " + std::to_string(report_.fluid.n_iterations) +
           " fluid iterations";
  }

  std::string write_picture(const std::string& png) override {
    if (last_fields_[0].empty()) return png;  // none after a restart with no step left
    char title[160];
    std::snprintf(title, sizeof title, "%s   t = %.3g s", case_.title.c_str(), system_.time);
    if constexpr (dim == 2) {
      CoupledPictureRequest r;
      r.grains_vtp = last_fields_[0];
      r.boundaries_vtp = last_fields_[1];
      r.fluid_vtu = last_fields_[2];
      r.title = title;
      render_coupled_picture(png, r);
    } else {
      PictureRequest r;
      r.grains_vtp = last_fields_[0];
      r.boundaries_vtp = last_fields_[1];
      r.dim = 3;
      r.field = case_.output.colour_by;
      r.title = title;
      render_picture(png, r);
    }
    return png;
  }

  void summarise(RunSummary& s) const override {
    s.n_bodies = system_.n_bodies();
    s.n_particles = system_.n_particles();
  }

  ModelState state() override {
    ModelState m;
    if constexpr (dim == 2) {
      m.grains_2d = &system_;
      if (fluid_) m.fluid_2d = &fluid_->solver();
    } else {
      m.grains_3d = &system_;
      if (fluid_) m.fluid_3d = &fluid_->solver();
    }
    if (stepper_) {
      for (const Point& f : stepper_->fixed_fluid_force())
        m.fixed_fluid_force.insert(m.fixed_fluid_force.end(), f.data(), f.data() + dim);
      for (const auto& t : stepper_->fixed_fluid_torque())
        m.fixed_fluid_torque.insert(m.fixed_fluid_torque.end(), t.data(), t.data() + Dim<dim>::n_spin);
    }
    return m;
  }

  const FluidModel<dim>& fluid() const { return *fluid_; }
  const grains::GrainSystem<dim>& grains() const { return system_; }

 private:
  std::string where(const std::string& key) const { return case_.source + ": key " + key; }

  // The grains give the porosity and the drag: the fluid's own fields must be left at their defaults.
  void check_fluid_fields() const {
    const auto& eps = fluid_->solver().porosity();
    if (std::any_of(eps.begin(), eps.end(), [](double e) { return e != 1.0; }))
      throw Error("fluid.porosity is set in a coupled case: the porosity comes from the grains", case_.source,
                  "remove fluid.porosity");
    const auto& gamma = fluid_->drag();
    if (std::any_of(gamma.begin(), gamma.end(), [](double g) { return g != 0.0; }))
      throw Error("fluid.drag is set in a coupled case: the drag comes from the grains and coupling.drag", case_.source,
                  "remove fluid.drag");
  }

  bool periodic_pairs() const {
    return std::any_of(case_.fluid.boundaries.begin(), case_.fluid.boundaries.end(),
                       [](const auto& b) { return b.type == "periodic"; });
  }

  // names_, after a restart built from the case's entries on first use (restart_names, with build()'s fill box:
  // the fluid's with periodic pairs, else none): only a refusal needs them, and the drag-validity warning, written
  // once a run (a restarted run that warns pays for one build then; one that does not warn, for none)
  const Names& names() {
    if (names_from_case_) {
      const auto& m = fluid_->mesh();
      names_ = restart_names(
          case_, system_,
          periodic_pairs() ? coupled_periodic_box<dim>(case_, m.lower(), m.upper()) : grains::PeriodicBox<dim>{});
      names_from_case_ = false;
    }
    return names_;
  }

  // The grains' periodic box from the fluid's periodic pairs (build.hpp, coupled_periodic_box); at a load
  // without the initial-overlap checks (set_periodic).
  void set_fluid_periodic_box(bool initial_overlaps = true) {
    const auto& m = fluid_->mesh();
    set_periodic(case_, coupled_periodic_box<dim>(case_, m.lower(), m.upper()), system_, initial_overlaps, names_);
  }

  // Checks that every grain lies in the fluid domain (clear errors before anything runs, naming the grain's
  // [[grains]] entry and CSV row: grain_name) and keeps the nodal volumes of the volume balance.
  void check_grains_in_fluid() {
    const auto& m = fluid_->mesh();
    const std::size_t n = system_.n_particles();
    std::vector<Point> x(n);
    const std::vector<double>& radius = system_.particles.radius;
    for (std::size_t p = 0; p < n; ++p) x[p] = system_.particle_position(int(p));
    Point lo = Point::Constant(1e300), hi = Point::Constant(-1e300);
    for (const Point& node : m.nodes()) lo = lo.cwiseMin(node), hi = hi.cwiseMax(node);
    const double extent = (hi - lo).minCoeff();
    for (std::size_t p = 0; p < n; ++p)
      if (2 * radius[p] > extent) {
        char what[200];
        std::snprintf(what, sizeof what,
                      "grain %zu (radius %.4g m) is larger than the fluid domain (%.4g m across at its narrowest)", p,
                      radius[p], extent);
        throw Error(what,
                    case_.source + ": " + grain_name(case_, names_, system_, int(p)) + " (keys grains, fluid.mesh)",
                    "use grains smaller than the domain, or a larger fluid mesh");
      }
    const mesh::PointLocator<dim> locator(m);
    coupling::CentroidTransfer<dim> pcm(m, locator);
    const coupling::LocateReport located = pcm.locate(x);
    if (located.n_outside > 0) {
      std::ostringstream what;
      const Point& at = x[std::size_t(located.first_outside)];
      what << "grain " << located.first_outside << " at (" << at.transpose() << ") is outside the fluid mesh";
      if (located.n_outside > 1) what << " (" << located.n_outside << " grains are)";
      throw Error(what.str(),
                  case_.source + ": " + grain_name(case_, names_, system_, located.first_outside) +
                      " (keys grains, fluid.mesh)",
                  "every grain centre must lie inside the fluid mesh: move the grain sets or enlarge the mesh");
    }
    nodal_volume_ = pcm.nodal_volume();
  }

  // p = rho_f g . x, zero at the highest node: the fluid at rest in its weight, so that the first step
  // (the predictor-corrector's predictor in particular) gives the grains their buoyancy.
  void hydrostatic_pressure() {
    auto& s = fluid_->solver();
    const Point g = s.parameters().gravity;
    const auto& nodes = fluid_->mesh().nodes();
    double top = -1e300;
    for (const Point& x : nodes) top = std::max(top, -g.dot(x));
    std::vector<double> p(nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) p[i] = s.parameters().density * (g.dot(nodes[i]) + top);
    s.set_state(s.velocity(), std::move(p));
  }

  void make_stepper() {
    coupling::CoupledParameters parameters = coupled_parameters(case_.coupling);
    // coupling.shell_sampled_drag is a 3D model (its key's doc): ignored in 2D, where its default would
    // otherwise be refused.
    if (dim == 2) parameters.shell_sampled_drag = false;
    stepper_ = std::make_unique<coupling::CoupledStepper<dim>>(system_, fluid_->solver(), fluid_->mesh(), parameters);
    // Its errors about a fixed set name the [[grains]] entry the user wrote: fixed group k is
    // fixed_tags_[k]; a set with free axes is one entry of its own tag (Case::validate).
    std::vector<std::string> names;
    for (const auto& tag : fixed_tags_) {
      std::string entry;
      for (std::size_t i = 0; i < case_.grains.size(); ++i)
        if (case_.grains[i].fixed && case_.fixed_set_tag(i) == tag) {
          entry += (entry.empty() ? "grains[" : ", grains[") + std::to_string(i) + "]";
        }
      names.push_back(entry + " (tag \"" + tag + "\")");
    }
    stepper_->set_fixed_set_names(std::move(names));
  }

  void warn_clamps(int n, double largest, double t) {
    char line[512];
    std::snprintf(line, sizeof line,
                  "t = %.6g s: the solid fraction reached %.4g > coupling.max_solid_fraction = %.4g at %d mesh "
                  "nodes and was clamped (the grains are denser than the mesh can hold there; a finer mesh than "
                  "the grains needs coupling.porosity = \"ocm\"); counted in monitors.csv column porosity_clamps, "
                  "not warned again",
                  t, largest, case_.coupling.max_solid_fraction, n);
    log::warning(line);
    warned_clamps_ = true;
  }

  // Each kind of trouble is warned about the first time; monitors.csv counts it at every step.
  void warn_once(long step) {
    const coupling::CoupledReport& r = report_;
    const double t = system_.time;
    if (r.n_porosity_clamps > 0 && !warned_clamps_) warn_clamps(r.n_porosity_clamps, r.max_solid_fraction, t);
    if (r.n_outside_mesh > 0 && !warned_outside_) {
      log::warning("t = " + std::to_string(t) + " s (step " + std::to_string(step + 1) +
                   "): " + std::to_string(r.n_outside_mesh) +
                   " grain centres are outside the fluid mesh and feel no fluid force (monitors.csv column "
                   "grains_outside_mesh); the grain walls should keep the grains inside the fluid domain");
      warned_outside_ = true;
    }
    if (r.n_outside_validity > 0 && !warned_validity_) {
      // the bound the first such grain crosses ("Reynolds number 0.003 not in [0.01, 10000]": a grain at rest
      // with the fluid is below a law's smallest Re; a dense bed below its smallest porosity)
      const std::string why =
          coupling::drag_validity(coupling::drag_law_from_name(case_.coupling.drag, "coupling.drag"))
              .explain(case_.coupling.drag, r.first_outside_reynolds, r.first_outside_porosity);
      const auto colon = why.find(": ");
      log::warning("t = " + std::to_string(t) + " s: " + std::to_string(r.n_outside_validity) + " grains (the first: " +
                   grain_name(case_, names(), system_, r.first_outside_validity, GrainAt::now) +
                   (colon == std::string::npos ? std::string() : ", " + why.substr(colon + 2)) +
                   ") are outside the validity range of coupling.drag = \"" + case_.coupling.drag +
                   "\" (docs/coupling.md); counted in monitors.csv column outside_drag_validity");
      warned_validity_ = true;
    }
    if (r.n_explicit_unstable > 0 && !warned_explicit_) {
      log::warning("t = " + std::to_string(t) + " s: " + std::to_string(r.n_explicit_unstable) +
                   " bodies have beta dt / m >= 1 with coupling.implicit_grain_drag = false: the explicit drag "
                   "oscillates or diverges; cut time.dt or set implicit_grain_drag = true");
      warned_explicit_ = true;
    }
  }

  const Case& case_;
  const std::vector<std::string> fixed_tags_ = case_.fixed_tags();  // the monitors' fixed-set columns
  grains::GrainSystem<dim> system_;
  Names names_;  // build_system's (a refused grain's [[grains]] entry and CSV row)
  bool refused_resolved_ = false;  // the last step refused grains wider than their elements (continuing_restart)
  bool names_from_case_ = false;  // a restart: names_ still to be built from the case (names())
  std::optional<FluidModel<dim>> fluid_;
  std::unique_ptr<coupling::CoupledStepper<dim>> stepper_;
  coupling::CoupledReport report_{};
  std::vector<double> nodal_volume_, initial_solid_flux_;
  std::array<std::string, 3> last_fields_;
  bool warned_clamps_ = false, warned_outside_ = false, warned_validity_ = false, warned_explicit_ = false;
};

template <int dim>
RunSummary run_coupled(const Case& c, const RunSettings& s, bool restart) {
  CoupledRun<dim> model(c);
  return run_loop(model, c, s, restart);
}

template <int dim>
std::string check(const Case& c) {
  CoupledRun<dim> model(c);
  model.build();
  std::ostringstream s;
  s << model.grains().n_bodies() << " bodies, " << model.grains().n_particles() << (dim == 2 ? " disks" : " spheres")
    << " in a fluid of " << model.fluid().mesh().n_nodes() << " nodes, " << model.fluid().mesh().n_simplices()
    << (dim == 2 ? " triangles" : " tetrahedra") << "; drag " << c.coupling.drag << ", porosity "
    << c.coupling.porosity;
  return s.str();
}

}  // namespace

bool is_coupled_case(const Case& c) { return c.fluid.enabled() && !c.grains.empty(); }

RunSummary run_coupled_case(const Case& c, const RunSettings& settings) {
  return c.dim == 2 ? run_coupled<2>(c, settings, false) : run_coupled<3>(c, settings, false);
}

RunSummary restart_coupled_run(const Case& c, const RunSettings& settings) {
  return c.dim == 2 ? run_coupled<2>(c, settings, true) : run_coupled<3>(c, settings, true);
}

std::string check_coupled_case(const Case& c) { return c.dim == 2 ? check<2>(c) : check<3>(c); }

std::unique_ptr<RunModel> make_coupled_model(const Case& c) {
  if (c.dim == 2) return std::make_unique<CoupledRun<2>>(c);
  return std::make_unique<CoupledRun<3>>(c);
}

}  // namespace grainflow::sim
