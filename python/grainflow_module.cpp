// The `grainflow` Python module (pybind11): case files, runs and restarts on the same typed
// structures as the CLI (sim::Case, sim::run_case, sim::restart_run, sim::check_case); a run stepped
// from Python (sim::Session: the CLI's run loop, files and messages); the grain system
// (grains::GrainSystem<2|3>) and the fluid solver (fluid::Solver<2|3>) with NumPy views, without
// copies, of their state arrays, and boundary conditions and forcing as Python callables of (x, t).
// See docs/python.md.
//
// The GIL: steps run with it released (the fluid assembles on OpenMP threads); a Python callable
// takes it for each call. A callable that raises on a worker thread cannot throw through OpenMP:
// its exception is kept (pending_error), the call returns NaN, and the exception is raised in
// Python when the step returns (or fails on the NaN).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <exception>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/session.hpp"
#include "grainflow/sim/simulation.hpp"

namespace py = pybind11;
using namespace grainflow;

namespace {

// A vector given from Python (list, tuple, NumPy array) of exactly dim numbers.
template <int dim>
typename Dim<dim>::Vec to_vec(const std::vector<double>& a, const char* what) {
  if (static_cast<int>(a.size()) != dim)
    throw Error(
        std::string(what) + " must have " + std::to_string(dim) + " components, got " + std::to_string(a.size()),
        "python", "");
  typename Dim<dim>::Vec v;
  for (int k = 0; k < dim; ++k) v[k] = a[k];
  return v;
}

template <int dim>
std::vector<double> from_vec(const typename Dim<dim>::Vec& v) {
  return std::vector<double>(v.data(), v.data() + dim);
}

// (n, dim) view of a std::vector of fixed-size Eigen vectors; `owner` keeps the system alive.
template <int dim>
py::array_t<double> vec_view(std::vector<typename Dim<dim>::Vec>& a, py::handle owner) {
  static_assert(sizeof(typename Dim<dim>::Vec) == dim * sizeof(double));
  const auto n = static_cast<py::ssize_t>(a.size());
  return py::array_t<double>({n, static_cast<py::ssize_t>(dim)},
                             {static_cast<py::ssize_t>(dim * sizeof(double)), static_cast<py::ssize_t>(sizeof(double))},
                             a.empty() ? nullptr : a.front().data(), owner);
}

py::array_t<double> scalar_view(std::vector<double>& a, py::handle owner) {
  return py::array_t<double>({static_cast<py::ssize_t>(a.size())}, {static_cast<py::ssize_t>(sizeof(double))},
                             a.empty() ? nullptr : a.data(), owner);
}

py::dict report_dict(const grains::StepReport& r) {
  py::dict d;
  d["n_substeps"] = r.n_substeps;
  d["n_iterations"] = r.n_iterations;
  d["n_contact_updates"] = r.n_contact_updates;
  d["n_contacts"] = r.n_contacts;
  d["n_active_contacts"] = r.n_active_contacts;
  d["max_interpenetration"] = r.max_interpenetration;
  d["max_overlap"] = r.max_overlap;
  d["converged"] = r.converged;
  d["n_halvings"] = r.n_halvings;
  return d;
}

py::dict summary_dict(const sim::RunSummary& s) {
  py::dict d;
  d["output_dir"] = s.output_dir;
  d["picture"] = s.picture;
  d["n_steps"] = s.n_steps;
  d["t_end"] = s.t_end;
  d["wall_seconds"] = s.wall_seconds;
  d["n_bodies"] = s.n_bodies;
  d["n_particles"] = s.n_particles;
  return d;
}

// A periodic span (lo, hi) given from Python, or None (not periodic along that axis).
py::object span_or_none(bool periodic, double lo, double hi) {
  return periodic ? py::object(py::make_tuple(lo, hi)) : py::object(py::none());
}

// GrainSystem.periodic's value: a copy of the box (grains::PeriodicBox), read-only.
template <int dim>
void bind_periodic_box(py::module_& m, const char* name) {
  using Box = grains::PeriodicBox<dim>;
  auto cls = py::class_<Box>(
      m, name,
      "A grain system's periodic box (docs/grains.md, \"Periodic boxes\", \"Lees-Edwards boundaries\"), a "
      "copy: GrainSystem.periodic returns it, GrainSystem.set_periodic sets it.");
  cls.def_property_readonly(
         "axis",
         [](const Box& b) {
           py::tuple t(dim);
           for (int k = 0; k < dim; ++k)
             t[static_cast<std::size_t>(k)] = py::bool_(b.axis[static_cast<std::size_t>(k)]);
           return t;
         },
         "Per axis: whether space repeats along it.")
      .def_property_readonly(
          "lo", [](const Box& b) { return from_vec<dim>(b.lo); },
          "The span's lower ends (0 off the periodic axes) [m].")
      .def_property_readonly(
          "hi", [](const Box& b) { return from_vec<dim>(b.hi); },
          "The span's upper ends (0 off the periodic axes) [m].")
      .def_property_readonly(
          "x", [](const Box& b) { return span_or_none(b.axis[0], b.lo[0], b.hi[0]); },
          "The span (lo, hi) along x [m], or None.")
      .def_property_readonly(
          "y", [](const Box& b) { return span_or_none(b.axis[1], b.lo[1], b.hi[1]); },
          "The span (lo, hi) along y [m], or None.");
  if constexpr (dim == 3)
    cls.def_property_readonly(
        "z", [](const Box& b) { return span_or_none(b.axis[2], b.lo[2], b.hi[2]); },
        "The span (lo, hi) along z [m], or None.");
  cls.def_property_readonly(
         "period",
         [](const Box& b) {
           std::vector<double> l(dim, 0.0);
           for (int k = 0; k < dim; ++k)
             if (b.axis[static_cast<std::size_t>(k)]) l[static_cast<std::size_t>(k)] = b.hi[k] - b.lo[k];
           return l;
         },
         "Per axis: the period L_k = hi - lo (0 off the periodic axes) [m].")
      .def("__bool__", &Box::any, "Whether any axis is periodic.")
      .def_readonly("lees_edwards", &Box::lees_edwards, "Whether the y faces' images are sheared (shear_rate != 0).")
      .def_readonly("shear_rate", &Box::shear_rate, "The Lees-Edwards shear rate gamma_dot [1/s] (0: plain periodic).")
      .def("shift", &Box::shift, py::arg("t"),
           "The Lees-Edwards images' shift along x at time t, s = gamma_dot L_y t (mod L_x), in [0, L_x) [m]: the "
           "image n periods up of a body at X is at X + n (L_y e_y + s e_x).")
      .def_property_readonly("jump_speed", &Box::jump_speed,
                             "The velocity of the image above relative to the body, gamma_dot L_y, along x [m/s].")
      .def(
          "wrapped",
          [](const Box& b, const std::vector<double>& x) { return from_vec<dim>(b.wrapped(to_vec<dim>(x, "x"))); },
          py::arg("x"), "x moved by whole periods into [lo, hi) along the periodic axes (no shear).")
      .def(
          "nearest",
          [](const Box& b, const std::vector<double>& d) { return from_vec<dim>(b.nearest(to_vec<dim>(d, "d"))); },
          py::arg("d"), "d moved by whole periods to |d_k| <= L_k / 2 along the periodic axes: the minimum image.")
      .def("__repr__", [name = std::string(name)](const Box& b) {
        if (!b.any()) return "<grainflow." + name + " (not periodic)>";
        auto number = [](double v) { return py::repr(py::float_(v)).cast<std::string>(); };  // shortest round trip
        std::string r = "<grainflow." + name;
        for (int k = 0; k < dim; ++k)
          if (b.axis[static_cast<std::size_t>(k)])
            r += std::string(" ") + "xyz"[k] + "=(" + number(b.lo[k]) + ", " + number(b.hi[k]) + ")";
        if (b.lees_edwards) r += " shear_rate=" + number(b.shear_rate);
        return r + ">";
      });
}

// GrainSystem.set_periodic: the box of the case layer's [periodic] x, y, z, shear_rate, affine_velocity
// (sim/build.cpp: periodic_box, set_periodic, build_system).
template <int dim>
void set_periodic_from_python(grains::GrainSystem<dim>& s, const std::optional<std::vector<double>>& x,
                              const std::optional<std::vector<double>>& y, const std::optional<std::vector<double>>& z,
                              double shear_rate, bool affine_velocity) {
  static const char* axis_name[] = {"x", "y", "z"};
  const std::optional<std::vector<double>>* span[] = {&x, &y, &z};
  grains::PeriodicBox<dim> box;
  for (int k = 0; k < 3; ++k) {
    if (!span[k]->has_value()) continue;
    const std::string key = std::string("set_periodic(") + axis_name[k] + "=...)";
    if (k >= dim)
      throw Error(std::string("the span along z is given to a 2D system"), key,
                  "remove z (a 2D system is periodic in x and y at most)");
    const std::vector<double>& a = **span[k];
    if (a.size() != 2)
      throw Error(std::string("the span along ") + axis_name[k] + " must be (lo, hi), it has " +
                      std::to_string(a.size()) + " numbers",
                  key, "give two numbers lo < hi, or None (not periodic)");
    box.axis[static_cast<std::size_t>(k)] = true;
    box.lo[k] = a[0];
    box.hi[k] = a[1];
  }
  box.lees_edwards = shear_rate != 0.0;
  box.shear_rate = shear_rate;
  if (affine_velocity && !box.lees_edwards)
    throw Error("affine_velocity is true without a shear rate", "set_periodic(affine_velocity=True)",
                "give shear_rate (Lees-Edwards boundaries), or leave affine_velocity False");
  const grains::PeriodicBox<dim> previous = s.periodic();
  s.set_periodic(box);  // throws before changing the box
  try {
    s.check_period_lengths();  // checked by the first list build too: here at once, as `grainflow check`
  } catch (const Error&) {
    try {
      s.set_periodic(previous);
    } catch (const Error&) {
      s.set_periodic(grains::PeriodicBox<dim>{});
    }
    throw;
  }
  if (affine_velocity) {  // the grains start on the affine field (as the case's periodic.affine_velocity)
    const double y_mid = 0.5 * (box.lo[1] + box.hi[1]);
    for (std::size_t b = 0; b < s.n_bodies(); ++b) s.bodies.v[b][0] += box.shear_rate * (s.bodies.x[b][1] - y_mid);
  }
}

// A (dim, dim) copy of a matrix (the stresses).
template <int dim>
py::array_t<double> matrix_copy(const Eigen::Matrix<double, dim, dim>& a) {
  py::array_t<double> r({static_cast<py::ssize_t>(dim), static_cast<py::ssize_t>(dim)});
  auto w = r.template mutable_unchecked<2>();
  for (int i = 0; i < dim; ++i)
    for (int j = 0; j < dim; ++j) w(i, j) = a(i, j);
  return r;
}

template <int dim>
void bind_grain_system(py::module_& m, const char* name) {
  using System = grains::GrainSystem<dim>;
  using Vec = typename Dim<dim>::Vec;
  const std::string d = std::to_string(dim);
  py::class_<System>(m, name,
                     ("Rigid bodies of disks/spheres in " + d +
                      "D, boundaries, and the NSCD (Moreau-Jean) step.\n\n"
                      "x, v and radius are NumPy views of the state, without copies: writing into them "
                      "changes the system. Adding grains or loading a checkpoint may reallocate the "
                      "arrays: take new views afterwards (older ones are then invalid).")
                         .c_str())
      .def(py::init<int>(), py::arg("n_materials") = 1)
      .def_property_readonly("n_materials", &System::n_materials)
      .def("set_n_materials", &System::set_n_materials, py::arg("n"))
      .def("set_friction", &System::set_friction, py::arg("m1"), py::arg("m2"), py::arg("mu"))
      .def("friction", &System::friction, py::arg("m1"), py::arg("m2"))
      .def("set_rolling_friction", &System::set_rolling_friction, py::arg("m1"), py::arg("m2"), py::arg("mu_r"))
      .def("rolling_friction", &System::rolling_friction, py::arg("m1"), py::arg("m2"))
      .def(
          "add_grain",
          [](System& s, const std::vector<double>& x, double radius, double density, int material,
             const std::vector<double>& v) {
            return s.add_grain(to_vec<dim>(x, "x"), radius, density, material,
                               v.empty() ? Vec::Zero().eval() : to_vec<dim>(v, "v"));
          },
          py::arg("x"), py::arg("radius"), py::arg("density") = 2500.0, py::arg("material") = 0,
          py::arg("v") = std::vector<double>{}, "Adds one grain; returns its body index.")
      .def(
          "add_cluster",
          [](System& s, const std::vector<std::vector<double>>& centres, const std::vector<double>& radii,
             double density, int material, const std::vector<double>& v) {
            std::vector<Vec> c;
            c.reserve(centres.size());
            for (const auto& p : centres) c.push_back(to_vec<dim>(p, "centre"));
            return s.add_cluster(c, radii, density, material, v.empty() ? Vec::Zero().eval() : to_vec<dim>(v, "v"));
          },
          py::arg("centres"), py::arg("radii"), py::arg("density") = 2500.0, py::arg("material") = 0,
          py::arg("v") = std::vector<double>{},
          "Adds a rigid cluster of particles (world centres and radii); returns its body index.")
      .def("set_fixed", &System::set_fixed, py::arg("body"), py::arg("fixed") = true)
      .def(
          "add_box",
          [](System& s, const std::vector<double>& lo, const std::vector<double>& hi, const std::string& tag,
             int material) {
            const int t = s.boundaries.add_tag(tag, material);
            s.boundaries.add_box(to_vec<dim>(lo, "lo"), to_vec<dim>(hi, "hi"), t);
            return t;
          },
          py::arg("lo"), py::arg("hi"), py::arg("name") = "wall", py::arg("material") = 0,
          "Axis-aligned box [lo, hi] with inward-facing walls, tagged `name`; returns the tag id.")
      .def(
          "set_periodic",
          [](System& s, const std::optional<std::vector<double>>& x, const std::optional<std::vector<double>>& y,
             const std::optional<std::vector<double>>& z, double shear_rate,
             bool affine_velocity) { set_periodic_from_python<dim>(s, x, y, z, shear_rate, affine_velocity); },
          py::kw_only(), py::arg("x") = py::none(), py::arg("y") = py::none(), py::arg("z") = py::none(),
          py::arg("shear_rate") = 0.0, py::arg("affine_velocity") = false,
          (std::string("The periodic box, as a case's [periodic] (docs/grains.md, \"Periodic boxes\"): x, y") +
           (dim == 3 ? ", z" : "") +
           ": (lo, hi) spans [m] along which space repeats, or None; a body's centre is wrapped into [lo, hi) "
           "after each step, contacts are found across the faces, walls must lie within the span and none on a "
           "face. shear_rate != 0: Lees-Edwards boundaries (x and y periodic" +
           (dim == 3 ? ", and z" : "") +
           ", no walls, no fixed bodies): the images across the y faces are shifted along x by shear_rate L_y t "
           "(mod L_x) and move at +-shear_rate L_y; affine_velocity adds shear_rate (y - y_mid) e_x to the "
           "bodies' velocities. Call it after adding the grains and walls (it checks them: a body outside the "
           "span, an overlap across a face, a period too short for the minimum image raise grainflow.Error, the "
           "box unchanged); no span turns periodicity off. Not in save()'s checkpoint: load() keeps the system's box "
           "(set it on a new system, before or after load()).")
              .c_str())
      .def_property_readonly(
          "periodic", [](const System& s) { return s.periodic(); },
          "The periodic box (a PeriodicBox2D/3D copy; false when not periodic).")
      .def_property_readonly(
          "stress", [](const System& s) { return matrix_copy<dim>(s.contact_stress()); },
          "A Lees-Edwards box's mean contact stress over the last step, compression positive, (dim, dim) copy "
          "[Pa] (2D: masses per metre of depth over the area): (1/(V dt)) sum of P l^T over the sub-steps and particle "
          "contacts (P the impulse on "
          "particle a, l the branch to the image of b the contact sees; the monitors' stress_*); zero "
          "before the first step and outside a Lees-Edwards box.")
      .def_property_readonly(
          "kinetic_stress", [](const System& s) { return matrix_copy<dim>(s.kinetic_stress()); },
          "The box's kinetic stress now, (1/V) sum of m v' v'^T, v' the velocity less the affine field "
          "shear_rate (y - y_mid) e_x, (dim, dim) copy (the monitors' kinetic_stress_*; zero unless every "
          "axis is periodic).")
      .def_property_readonly("n_bodies", &System::n_bodies)
      .def_property_readonly("n_particles", &System::n_particles)
      .def_property(
          "gravity", [](const System& s) { return from_vec<dim>(s.gravity); },
          [](System& s, const std::vector<double>& g) { s.gravity = to_vec<dim>(g, "gravity"); })
      .def_readwrite("time", &System::time)
      .def("kinetic_energy", &System::kinetic_energy)
      .def("mass", &System::mass, py::arg("body"))
      .def("min_radius", &System::min_radius)
      .def("max_radius", &System::max_radius)
      .def(
          "step", [](System& s, double dt) { return report_dict(s.step(dt)); }, py::arg("dt"),
          "Advances by dt (with sub-steps); returns the step report as a dict.")
      .def(
          "validate", [](const System& s, double overlap_tolerance) { s.validate(overlap_tolerance); },
          py::arg("overlap_tolerance") = 1e-3)
      .def_property_readonly(
          "x", [](py::object self) { return vec_view<dim>(self.cast<System&>().bodies.x, self); },
          "Body centres of mass, (n_bodies, dim) view [m].")
      .def_property_readonly(
          "v", [](py::object self) { return vec_view<dim>(self.cast<System&>().bodies.v, self); },
          "Body velocities, (n_bodies, dim) view [m/s].")
      .def_property_readonly(
          "force", [](py::object self) { return vec_view<dim>(self.cast<System&>().bodies.force, self); },
          "External force per body held over the sub-steps, (n_bodies, dim) view [N].")
      .def_property_readonly(
          "radius", [](py::object self) { return scalar_view(self.cast<System&>().particles.radius, self); },
          "Particle radii, (n_particles,) view [m].")
      .def_property_readonly(
          "fixed",
          [](const System& s) {
            py::array_t<bool> a(static_cast<py::ssize_t>(s.n_bodies()));
            auto r = a.mutable_unchecked<1>();
            for (std::size_t b = 0; b < s.n_bodies(); ++b) r(b) = s.bodies.fixed[b] != 0;
            return a;
          },
          "Per body: whether it is fixed (kinematic, [[grains]] fixed; docs/grains.md), (n_bodies,) copy.")
      .def_property_readonly(
          "fixed_force",
          [](const System& s) {
            py::array_t<double> a({static_cast<py::ssize_t>(s.fixed_force.size()), static_cast<py::ssize_t>(dim)});
            auto r = a.template mutable_unchecked<2>();
            for (std::size_t g = 0; g < s.fixed_force.size(); ++g)
              for (int k = 0; k < dim; ++k) r(g, k) = s.fixed_force[g][k];
            return a;
          },
          "Per fixed set (group; Simulation.fixed_tags names them): the free grains' contact force on it, the "
          "mean over the last step, (n_sets, dim) copy [N; N/m in 2D]; the monitors' force_<tag>_*.")
      .def(
          "fixed_set_position",
          [](const System& s, int group) {
            py::array_t<double> a(static_cast<py::ssize_t>(dim));
            auto r = a.mutable_unchecked<1>();
            const auto x = s.fixed_set_position(group);
            for (int k = 0; k < dim; ++k) r(k) = x[k];
            return a;
          },
          py::arg("group"),
          "A fixed set's mean centre of its bodies, (dim,) copy [m] (with free axes, [[grains]] free: the "
          "monitors' position_<tag>_*; docs/grains.md, \"Fixed sets: motion times, free directions\").")
      .def(
          "fixed_set_velocity",
          [](const System& s, int group) {
            py::array_t<double> a(static_cast<py::ssize_t>(dim));
            auto r = a.mutable_unchecked<1>();
            const auto v = s.fixed_set_velocity(group);
            for (int k = 0; k < dim; ++k) r(k) = v[k];
            return a;
          },
          py::arg("group"), "A fixed set's velocity (its first body's: a set with free axes moves as one; a freely "
          "rotating set's centre of mass's, 0 about a pivot), (dim,) copy [m/s].")
      .def("fixed_set_angle", &System::fixed_set_angle, py::arg("group"),
           "A freely rotating fixed set's angle about its axis [rad] ([[grains]] free_rotation: the monitors' "
           "angle_<tag>): the angle it has turned since the start, accumulated over its sub-steps (2D and 3D, "
           "unbounded; held in the checkpoint); 0 for other sets.")
      .def("fixed_set_angular_velocity", &System::fixed_set_angular_velocity, py::arg("group"),
           "A freely rotating fixed set's angular velocity about its axis [rad/s] (the monitors' "
           "angular_velocity_<tag>); 0 for other sets.")
      .def_property_readonly(
          "fixed_torque",
          [](const System& s) {
            using Spin = typename System::Spin;
            constexpr int ns = Spin::RowsAtCompileTime;
            py::array_t<double> a({static_cast<py::ssize_t>(s.fixed_torque.size()), static_cast<py::ssize_t>(ns)});
            auto r = a.template mutable_unchecked<2>();
            for (std::size_t g = 0; g < s.fixed_torque.size(); ++g)
              for (int k = 0; k < ns; ++k) r(g, k) = s.fixed_torque[g][k];
            return a;
          },
          "Per fixed set: the free grains' contact torque on it, summed about each body's own centre, the mean "
          "over the last step, (n_sets, 1) in 2D, (n_sets, 3) in 3D, copy [N m; N m/m in 2D].")
      .def_property_readonly(
          "particle_positions",
          [](const System& s) {
            py::array_t<double> a({static_cast<py::ssize_t>(s.n_particles()), static_cast<py::ssize_t>(dim)});
            auto r = a.template mutable_unchecked<2>();
            for (std::size_t p = 0; p < s.n_particles(); ++p) {
              const Vec c = s.particle_position(static_cast<int>(p));
              for (int k = 0; k < dim; ++k) r(p, k) = c[k];
            }
            return a;
          },
          "Particle centres in the world, (n_particles, dim) copy [m].")
      .def(
          "save",
          [](const System& s, const std::string& path) {
            std::ofstream out(path, std::ios::binary);
            if (!out) throw Error("cannot open for writing", path, "check the directory");
            s.save(out);
            out.close();
            if (!out) throw Error("could not write the grains checkpoint", path, "check disk space");
          },
          py::arg("path"), "Writes the complete state (exact restart).")
      .def(
          "load",
          [](System& s, const std::string& path) {
            std::ifstream in(path, std::ios::binary);
            if (!in) throw Error("cannot open for reading", path, "give an existing checkpoint file");
            s.load(in);
          },
          py::arg("path"), "Replaces the whole state by a checkpoint written by save().");
}

// The first exception raised by a Python callable during a step (see the file comment).
class PendingError {
 public:
  void keep(std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::move(e);
  }
  // Raises the kept exception, if any (with the GIL held).
  void raise() {
    std::exception_ptr e;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      std::swap(e, error_);
    }
    if (e) std::rethrow_exception(e);
  }

 private:
  std::mutex mutex_;
  std::exception_ptr error_;
};

PendingError& pending_error() {
  static PendingError p;
  return p;
}

// Runs f (a step) with the GIL released; an exception of a Python callable kept during it wins over
// what f threw or returned (a divergence caused by the NaN it returned).
template <class F>
auto calling_callables(F&& f) -> decltype(f()) {
  using Result = decltype(f());
  if constexpr (std::is_void_v<Result>) {
    calling_callables([&] { return (f(), 0); });
  } else {
    std::optional<Result> result;
    try {
      py::gil_scoped_release release;
      result.emplace(f());
    } catch (...) {
      pending_error().raise();
      throw;
    }
    pending_error().raise();
    return std::move(*result);
  }
}

// A Python callable shared by copies of a std::function; released with the GIL held.
std::shared_ptr<py::function> share(py::function f) {
  return std::shared_ptr<py::function>(new py::function(std::move(f)), [](py::function* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
}

// f(x, t) -> dim numbers, for any thread.
template <int dim>
typename fluid::Solver<dim>::VectorFunction vector_function(py::function f, std::string what) {
  auto fn = share(std::move(f));
  return [fn, what](const Vec<dim>& x, double t) -> Vec<dim> {
    py::gil_scoped_acquire gil;
    try {
      py::array_t<double> xa(dim, x.data());
      return to_vec<dim>((*fn)(xa, t).template cast<std::vector<double>>(), what.c_str());
    } catch (...) {
      pending_error().keep(std::current_exception());
      return Vec<dim>::Constant(std::numeric_limits<double>::quiet_NaN());
    }
  };
}

// A constant (dim numbers) or a callable of (x, t).
template <int dim>
typename fluid::Solver<dim>::VectorFunction vector_function_of(const py::object& value, const std::string& what) {
  if (py::isinstance<py::function>(value)) return vector_function<dim>(value.cast<py::function>(), what);
  const Vec<dim> u = to_vec<dim>(value.cast<std::vector<double>>(), what.c_str());
  return [u](const Vec<dim>&, double) { return u; };
}

// (n_nodes, dim) or (n_nodes,) view of a node-major fluid array; `owner` keeps the solver alive.
py::array_t<double> nodal_view(std::vector<double>& a, int components, py::handle owner, bool writeable = true) {
  const auto n = static_cast<py::ssize_t>(a.size() / std::size_t(components));
  py::array_t<double> view = components == 1
                                 ? py::array_t<double>({n}, {static_cast<py::ssize_t>(sizeof(double))}, a.data(), owner)
                                 : py::array_t<double>({n, static_cast<py::ssize_t>(components)},
                                                       {static_cast<py::ssize_t>(components * sizeof(double)),
                                                        static_cast<py::ssize_t>(sizeof(double))},
                                                       a.data(), owner);
  if (!writeable) py::detail::array_proxy(view.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return view;
}

py::dict fluid_report_dict(const fluid::StepReport& r) {
  py::dict d;
  d["n_iterations"] = r.n_iterations;
  d["n_linear_iterations"] = r.n_linear_iterations;
  // The factorisation reuse's counts: monitors.csv's factorisations, backoff_solves, backoff_solves_left
  // (fluid_... in a coupled run), named here as n_iterations is for its column iterations.
  d["n_factorisations"] = r.n_factorisations;
  d["n_backoff_solves"] = r.n_backoff_solves;
  d["backoff_solves_left"] = r.backoff_solves_left;
  d["change"] = r.change;
  d["divergence_norm"] = r.divergence_norm;
  d["assembly_seconds"] = r.assembly_seconds;
  d["solve_seconds"] = r.solve_seconds;
  return d;
}

template <int dim>
void bind_fluid_solver(py::module_& m, const char* name) {
  using Solver = fluid::Solver<dim>;
  const std::string d = std::to_string(dim);
  py::class_<Solver>(m, name,
                     ("The stabilised P1-P1 (VANS) fluid solver of a " + d +
                      "D run (Simulation.fluid).\n\n"
                      "velocity, pressure, porosity and solid_flux are NumPy views of the nodal state, "
                      "without copies: writing into them changes the solver's state. A restart "
                      "replaces the arrays: take new views afterwards.")
                         .c_str())
      .def_property_readonly("n_nodes", [](const Solver& s) { return s.mesh().n_nodes(); })
      .def_property_readonly("time", &Solver::time)
      .def_property_readonly("step_index", &Solver::step_index)
      .def_property_readonly(
          "nodes",
          [](py::object self) {
            const auto& nodes = self.cast<Solver&>().mesh().nodes();
            auto& a = const_cast<std::vector<Vec<dim>>&>(nodes);  // exposed read-only
            py::array_t<double> v = vec_view<dim>(a, self);
            py::detail::array_proxy(v.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
            return v;
          },
          "Mesh node positions, (n_nodes, dim) read-only view [m].")
      .def_property_readonly(
          "velocity", [](py::object self) { return nodal_view(self.cast<Solver&>().velocity_data(), dim, self); },
          "Interstitial fluid velocity u at the nodes, (n_nodes, dim) view [m/s].")
      .def_property_readonly(
          "pressure", [](py::object self) { return nodal_view(self.cast<Solver&>().pressure_data(), 1, self); },
          "Pressure at the nodes, (n_nodes,) view [Pa].")
      .def_property_readonly(
          "porosity", [](py::object self) { return nodal_view(self.cast<Solver&>().porosity_data(), 1, self); },
          "Fluid volume fraction eps at the nodes, (n_nodes,) view, in (0, 1] (checked at each step).")
      .def_property_readonly(
          "solid_flux", [](py::object self) { return nodal_view(self.cast<Solver&>().solid_flux_data(), dim, self); },
          "Solid volume flux phi v at the nodes, (n_nodes, dim) view [m/s].")
      .def("set_wall", &Solver::set_wall, py::arg("name"), "No-slip wall on the physical group `name`.")
      .def("set_slip", &Solver::set_slip, py::arg("name"), "Slip wall (u . n = 0) on `name`.")
      .def("set_open", &Solver::set_open, py::arg("name"), py::arg("pressure") = 0.0,
           "Open boundary (traction -p n) on `name`.")
      .def("set_backflow_stabilisation", &Solver::set_backflow_stabilisation, py::arg("name"), py::arg("beta"),
           "Backflow stabilisation factor beta >= 0 of the open boundary `name` (default 1, 0: none).")
      .def(
          "set_velocity",
          [](Solver& s, const std::string& boundary, const py::object& value) {
            if (py::isinstance<py::function>(value)) {
              s.set_velocity(boundary, vector_function_of<dim>(value, "velocity of boundary " + boundary));
            } else {  // numbers: a constant (the constant zero agrees with a wall on a shared facet)
              const std::string what = "velocity of boundary " + boundary;
              s.set_velocity(boundary, to_vec<dim>(value.cast<std::vector<double>>(), what.c_str()));
            }
          },
          py::arg("name"), py::arg("velocity"),
          "Prescribed velocity on `name`: dim numbers, or a callable f(x, t) of the node position (a NumPy "
          "array of dim numbers) and the time, returning dim numbers.")
      .def(
          "set_body_force",
          [](Solver& s, const py::object& value) {
            if (value.is_none())
              s.set_body_force({});
            else
              s.set_body_force(vector_function_of<dim>(value, "body force"));
          },
          py::arg("force"),
          "Momentum source f [N/m^3] added to the fluid: dim numbers, a callable f(x, t) (evaluated at the "
          "quadrature points, possibly from several threads), or None to remove it.")
      .def("flux", &Solver::flux, py::arg("name"), "Volume flux of eps u . n through `name` [m^3/s].")
      .def(
          "force", [](const Solver& s, const std::string& b) { return from_vec<dim>(s.force(b)); }, py::arg("name"),
          "Force of the liquid on the boundary `name` [N; N/m in 2D]: the reactions at its nodes plus the pressure "
          "on its solid share, int p phi N_i n (docs/coupling.md \"How momentum is exchanged\"; monitors' "
          "fluid_force_<name>_*).")
      .def(
          "torque",
          [](const Solver& s, const std::string& b, const std::vector<double>& centre) {
            const auto t = s.torque(b, to_vec<dim>(centre, "torque's centre"));
            return std::vector<double>(t.data(), t.data() + Dim<dim>::n_spin);
          },
          py::arg("name"), py::arg("centre"),
          "Moment of the liquid's node forces on the boundary `name` about `centre` [N m; N m/m in 2D, a list of one "
          "number, z]: sum (x_a - centre) x f_a over the nodes whose f_a force(name) sums (monitors' "
          "fluid_torque_<name>_*, about the origin).")
      .def_property_readonly("last_report", [](const Solver& s) { return fluid_report_dict(s.last_report()); });
}

template <int dim>
void check_porosity(const fluid::Solver<dim>& s) {
  const auto& eps = s.porosity();
  for (std::size_t i = 0; i < eps.size(); ++i)
    if (!(eps[i] > 0.0 && eps[i] <= 1.0))
      throw Error("porosity " + std::to_string(eps[i]) + " outside (0, 1]",
                  "fluid porosity at node " + std::to_string(i),
                  "the fluid volume fraction must be positive and at most one");
}

// Values written into the porosity view are checked before each step, as set_porosity checks them.
void check_state(sim::Session& s) {
  const sim::ModelState m = s.state();
  if (m.fluid_2d) check_porosity(*m.fluid_2d);
  if (m.fluid_3d) check_porosity(*m.fluid_3d);
}

sim::RunSettings session_settings(const std::string& output_dir, bool quiet) {
  sim::RunSettings s;
  s.output_dir = output_dir;
  s.quiet = quiet;
  // As the CLI's --quiet: warnings and errors only.
  log::set_level(quiet ? log::Level::warning : log::Level::info);
  return s;
}

// Rows of `columns` values from a flat row-major copy (ModelState's per-fixed-set fields).
py::array_t<double> fixed_set_rows(const std::vector<double>& flat, int columns) {
  const auto n = static_cast<py::ssize_t>(flat.size() / static_cast<std::size_t>(columns));
  py::array_t<double> a({n, static_cast<py::ssize_t>(columns)});
  auto r = a.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i)
    for (py::ssize_t k = 0; k < columns; ++k) r(i, k) = flat[static_cast<std::size_t>(i * columns + k)];
  return a;
}

void bind_simulation(py::module_& m) {
  using sim::Session;
  py::class_<Session>(m, "Simulation",
                      "A run stepped from Python: the model of a case (grains or fluid) and the CLI's run loop, "
                      "with the same output directory, monitors, fields, checkpoints, progress line and error "
                      "messages as `grainflow run`.\n\n"
                      "Simulation(case, output_dir='out', overrides=[], quiet=False): case is a Case or the path "
                      "of a case file (overrides, 'key=value' as the CLI's --set, apply to a path). Making it "
                      "builds the state and writes the initial output.")
      .def(py::init([](const py::object& c, const std::string& output_dir, const std::vector<std::string>& overrides,
                       bool quiet) {
             sim::RunSettings settings = session_settings(output_dir, quiet);
             sim::Case parsed =
                 py::isinstance<sim::Case>(c) ? c.cast<sim::Case>() : sim::load_case(c.cast<std::string>(), overrides);
             if (py::isinstance<sim::Case>(c) && !overrides.empty())
               throw Error("overrides apply to a case file's path, not to a loaded Case", "Simulation",
                           "give them to load_case(path, overrides)");
             return calling_callables([&] { return std::make_unique<Session>(std::move(parsed), settings); });
           }),
           py::arg("case"), py::arg("output_dir") = "out", py::arg("overrides") = std::vector<std::string>{},
           py::arg("quiet") = false)
      .def_static(
          "restart",
          [](const std::string& output_dir, const std::vector<std::string>& overrides, bool quiet) {
            sim::RunSettings settings = session_settings(output_dir, quiet);
            return calling_callables([&] { return Session::restart(output_dir, overrides, settings); });
          },
          py::arg("output_dir"), py::arg("overrides") = std::vector<std::string>{}, py::arg("quiet") = false,
          "Continues the run in output_dir from its checkpoint, as `grainflow restart` (overrides such as "
          "'time.end=...' apply to its resolved case).")
      .def_property_readonly(
          "case", [](const Session& s) { return s.case_file(); }, "The case (a copy).")
      .def_property_readonly("output_dir", [](const Session& s) { return s.settings().output_dir; })
      .def_property_readonly("time", &Session::time, "Simulated time [s].")
      .def_property_readonly("dt", [](const Session& s) { return s.case_file().time.dt; })
      .def_property_readonly("end_time", [](const Session& s) { return s.case_file().time.end; })
      .def_property_readonly(
          "fixed_tags", [](const Session& s) { return s.case_file().fixed_tags(); },
          "The fixed grain sets' tags, in the order of GrainSystem.fixed_force's rows (an untagged set: grains<i>).")
      .def_property_readonly(
          "fixed_fluid_force",
          [](Session& s) { return fixed_set_rows(s.state().fixed_fluid_force, s.case_file().dim); },
          "Per fixed set (rows as fixed_tags) of a coupled run: the fluid's force on it in the last step (drag and "
          "pressure-gradient force, the reaction of what the fluid received; docs/coupling.md), (n_sets, dim) "
          "copy [N; N/m in 2D], (0, dim) before the first step; the monitors' fluid_force_<tag>_*.")
      .def_property_readonly(
          "fixed_fluid_torque",
          [](Session& s) { return fixed_set_rows(s.state().fixed_fluid_torque, s.case_file().dim == 2 ? 1 : 3); },
          "Per fixed set of a coupled run: the fluid's torque on it, summed about each body's own centre, "
          "(n_sets, 1) in 2D, (n_sets, 3) in 3D, copy [N m; N m/m in 2D]; the monitors' fluid_torque_<tag>_*.")
      .def_property_readonly("step_index", &Session::step_index, "Steps done since the start of the run.")
      .def_property_readonly("n_steps", &Session::n_steps, "The step count of time.end (1 for a steady case).")
      .def_property_readonly("finished", &Session::finished)
      .def_property_readonly("steady", &Session::steady)
      .def(
          "step",
          [](Session& s) {
            check_state(s);
            return calling_callables([&] { return s.step(); });
          },
          "One step of time.dt (a steady case: the steady solve), with its monitor row, and the fields and "
          "checkpoint the case's cadences call for; returns the progress note.")
      .def(
          "advance_to",
          [](Session& s, double t) {
            check_state(s);
            return calling_callables([&] { return s.advance_to(t); });
          },
          py::arg("t"),
          "Steps until the time is t (within half a step), with the progress line; returns the steps done.")
      .def(
          "run",
          [](Session& s) {
            check_state(s);
            return summary_dict(calling_callables([&] { return s.run(); }));
          },
          "Steps to time.end with the progress line and closes (final picture); returns the summary.")
      .def(
          "write_output", [](Session& s) { calling_callables([&] { s.write_output(); }); },
          "Writes the fields now (the next output number), besides the case's output.interval.")
      .def(
          "checkpoint", [](Session& s) { calling_callables([&] { s.checkpoint(); }); },
          "Writes checkpoint.bin now (restart continues from here).")
      .def(
          "close", [](Session& s) { return summary_dict(calling_callables([&] { return s.close(); })); },
          "Writes the final picture and returns the summary, as at the end of `grainflow run`, and closes the run's "
          "log.txt (so does dropping the Simulation).")
      .def_property_readonly(
          "grains",
          [](py::object self) -> py::object {
            const sim::ModelState st = self.cast<Session&>().state();
            if (st.grains_2d) return py::cast(st.grains_2d, py::return_value_policy::reference_internal, self);
            if (st.grains_3d) return py::cast(st.grains_3d, py::return_value_policy::reference_internal, self);
            return py::none();
          },
          "The grain system (GrainSystem2D/3D, a reference: edits change the run), or None.")
      .def_property_readonly(
          "fluid",
          [](py::object self) -> py::object {
            const sim::ModelState st = self.cast<Session&>().state();
            if (st.fluid_2d) return py::cast(st.fluid_2d, py::return_value_policy::reference_internal, self);
            if (st.fluid_3d) return py::cast(st.fluid_3d, py::return_value_policy::reference_internal, self);
            return py::none();
          },
          "The fluid solver (FluidSolver2D/3D, a reference: edits change the run), or None.")
      .def("__repr__", [](const Session& s) {
        return "<grainflow.Simulation '" + s.case_file().title + "' t=" + std::to_string(s.time()) + " step " +
               std::to_string(s.step_index()) + "/" + std::to_string(s.n_steps()) + " in '" + s.settings().output_dir +
               "'>";
      });
}

}  // namespace

PYBIND11_MODULE(grainflow, m) {
  m.doc() = "grainflow: FEM-DEM simulation of immersed granular flows (see docs/python.md).";

  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });

  py::class_<sim::TimeCase>(m, "TimeCase")
      .def_readwrite("dt", &sim::TimeCase::dt)
      .def_readwrite("end", &sim::TimeCase::end);
  py::class_<sim::OutputCase>(m, "OutputCase")
      .def_readwrite("interval", &sim::OutputCase::interval)
      .def_readwrite("checkpoint_interval", &sim::OutputCase::checkpoint_interval)
      .def_readwrite("progress", &sim::OutputCase::progress);
  py::class_<sim::Case>(m, "Case", "A parsed, validated case file (the CLI's sim::Case).")
      .def_readonly("dim", &sim::Case::dim)
      .def_readwrite("title", &sim::Case::title)
      .def_readonly("source", &sim::Case::source)
      .def_property(
          "time", [](sim::Case& c) -> sim::TimeCase& { return c.time; },
          [](sim::Case& c, const sim::TimeCase& t) { c.time = t; }, py::return_value_policy::reference_internal)
      .def_property(
          "output", [](sim::Case& c) -> sim::OutputCase& { return c.output; },
          [](sim::Case& c, const sim::OutputCase& o) { c.output = o; }, py::return_value_policy::reference_internal)
      .def("gravity_vector", &sim::Case::gravity_vector)
      .def("validate", &sim::Case::validate)
      .def("__repr__", [](const sim::Case& c) {
        return "<grainflow.Case '" + c.title + "' dim=" + std::to_string(c.dim) + " from '" + c.source + "'>";
      });

  m.def("load_case", &sim::load_case, py::arg("path"), py::arg("overrides") = std::vector<std::string>{},
        "Reads, overrides ('key=value', as the CLI's --set) and validates a case file.");
  m.def("load_case_text", &sim::load_case_text, py::arg("text"), py::arg("name") = "<python>",
        py::arg("overrides") = std::vector<std::string>{},
        "As load_case, from a TOML string; `name` stands for the file name in messages.");
  m.def(
      "run",
      [](const sim::Case& c, const std::string& output_dir, bool quiet) {
        sim::RunSettings s;
        s.output_dir = output_dir;
        s.quiet = quiet;
        sim::RunSummary r;
        {
          py::gil_scoped_release release;
          r = sim::run_case(c, s);
        }
        return summary_dict(r);
      },
      py::arg("case"), py::arg("output_dir") = "out", py::arg("quiet") = true,
      "Runs a case from its initial state, writing the same output as `grainflow run`.");
  m.def(
      "restart",
      [](const std::string& output_dir, const std::vector<std::string>& overrides, bool quiet) {
        sim::RunSettings s;
        s.output_dir = output_dir;
        s.quiet = quiet;
        sim::RunSummary r;
        {
          py::gil_scoped_release release;
          r = sim::restart_run(output_dir, overrides, s);
        }
        return summary_dict(r);
      },
      py::arg("output_dir"), py::arg("overrides") = std::vector<std::string>{}, py::arg("quiet") = true,
      "Continues the run in output_dir from its checkpoint, as `grainflow restart`.");
  m.def("check", &sim::check_case, py::arg("case"),
        "Builds the case's grains and boundaries and validates them; returns a one-line description.");

  bind_periodic_box<2>(m, "PeriodicBox2D");
  bind_periodic_box<3>(m, "PeriodicBox3D");
  bind_grain_system<2>(m, "GrainSystem2D");
  bind_grain_system<3>(m, "GrainSystem3D");
  bind_fluid_solver<2>(m, "FluidSolver2D");
  bind_fluid_solver<3>(m, "FluidSolver3D");
  bind_simulation(m);
}
