// The NSCD step of GrainSystem: the outer step and its sub-steps (step, substep: the sub-step rule,
// the halving of a sub-step that does not converge), the free velocity, the integration of positions
// and orientations, the warm-start cache, the walls' impulses and the state a rejected sub-step is
// redone from; the walls that slide along a periodic axis are carried back near the span
// (carry_slid_walls). The contact detection and set-up are in contact_setup.cpp, the NLGS solve of a
// sub-step's contacts in contact_solve.cpp (whose file comment writes out the contact problem and the
// sweeps), the fixed sets' motions in fixed_sets.cpp.
//
// Per sub-step of size h (Moreau-Jean, Jean 1999; PHYSICS.md):
//   free velocity  v* = v + h (g + f/m),  w* = w + h I^-1 (tau - w x I w)   (compute_free_velocity)
//   contacts, their impulses and v+ (contact_setup.cpp, contact_solve.cpp); then x <- x + h v+,
//   orientation with w+ (integrate_positions).
// Outer step dt: n = max(n_min, ceil(8 v_max dt / r_min)) sub-steps, v_max = max |v| + |w| extent
// (the fixed sets' with a motion at the speed they can reach within the step: fixed_motion_speed) +
// |g| dt, plus the speed of the walls that can reach a grain within dt (reachable_boundary_speed).
// A sub-step that does not converge is redone from its saved state as two half sub-steps (recursively, up to
// max_halvings), counted in the report and logged. Halving only helps the solve: overlaps past the allowed one are
// corrected over the unhalved sub-step h0, and "at rest" is judged over h0 (setup_contacts, substep).
//
// Determinism: detection runs in parallel over contiguous particle ranges whose results are
// concatenated in range order, and each particle's contacts are sorted by key, so the contact list
// is the same for any number of threads; the NLGS is serial; all sums are in contact order.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/grains/divergence.hpp"
#include "grainflow/grains/frames.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/grains/products.hpp"
#include "grainflow/grains/threads.hpp"

namespace grainflow::grains {

namespace {

using detail::parallel_threshold;
using detail::roll_couple;

inline double integrate_orientation(double q, const Dim<2>::Spin& w, double h) { return q + h * w[0]; }
inline Eigen::Quaterniond integrate_orientation(const Eigen::Quaterniond& q, const Vec3& w, double h) {
  const double angle = w.norm() * h;
  if (angle == 0.0) return q;
  Eigen::Quaterniond out = Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / w.norm())) * q;
  out.normalize();
  return out;
}

// Walls sliding along a periodic axis (a shear cell's plate, a belt) are carried near the span: a tag
// that slides or has slid along a periodic axis k (a velocity along k, or its centre moved along k since
// its motion began: GrainSystem::set_periodic's rule) and whose points' middle lies n periods off the span
// [lo, lo + L), |n| >= 2, is moved back by m = n - sign(n) whole periods, to one period off. Only its
// centre c(t) moves (by one fma: c - m L correctly rounded); X0 and c0 stay, so its points
// c(t) + R(t) (X0 - c0) keep their exact offsets and its velocity, rotation and motion law are as they
// were. The walls repeat with the box: the same contacts, met through other images (contact_setup.cpp,
// element_shifts), but the coordinates stay of the box's size however long it slides, and with them the
// round-off of the motion's sum, of the contacts' gaps and lever arms and of the identification of points
// across the faces (to 1e-10 of the periods). A wall never more than 1.5 periods off the span (its middle
// within one period of it) is never moved: those runs are unchanged bit for bit.
template <int dim>
void carry_slid_walls(Boundaries<dim>& b, const PeriodicBox<dim>& box) {
  for (int t = 0; t < b.n_tags(); ++t) {
    const auto ts = static_cast<std::size_t>(t);
    bool moved = false;
    for (int k = 0; k < dim; ++k) {
      if (!box.axis[static_cast<std::size_t>(k)] ||
          (b.tag_velocity[ts][k] == 0.0 && b.tag_centre[ts][k] == b.tag_reference_centre[ts][k]))
        continue;
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t i = 0; i < b.points.size(); ++i)
        if (b.point_tag[i] == t) lo = std::min(lo, b.points[i][k]), hi = std::max(hi, b.points[i][k]);
      const double period = box.hi[k] - box.lo[k];
      const double n = std::floor((0.5 * (lo + hi) - box.lo[k]) / period);
      if (!(std::abs(n) >= 2.0) || !std::isfinite(n)) continue;  // (no points: NaN)
      b.tag_centre[ts][k] = std::fma(-(n - std::copysign(1.0, n)), period, b.tag_centre[ts][k]);
      moved = true;
    }
    if (moved)  // advance's placement
      for (std::size_t i = 0; i < b.points.size(); ++i)
        if (b.point_tag[i] == t)
          b.points[i] = b.tag_centre[ts] +
                        Dim<dim>::rotate(b.tag_rotation[ts], b.reference_points[i] - b.tag_reference_centre[ts]);
  }
}

}  // namespace

template <int dim>
double GrainSystem<dim>::alert_distance() const {
  return parameters.alert_absolute > 0 ? parameters.alert_absolute : parameters.alert_relative * min_radius();
}

template <int dim>
double GrainSystem<dim>::max_grain_speed(bool free_only) const {
  double s = 0.0;
  for (std::size_t b = 0; b < bodies.size(); ++b)
    if (!(free_only && bodies.fixed[b]))
      s = std::max(s, bodies.v[b].norm() + bodies.omega[b].norm() * bodies.extent[b]);
  return s;
}

// A boundary element (segment, triangle, vertex) matters to the sub-step rule only if it can come
// within the alert distance of a grain's surface during the step: its distance to the box around the
// particle centres, grown by r_max + alert + (grain speed) dt, must be below v_e dt, where v_e is the
// element's largest vertex speed (a rigid motion's speed is a convex function of the position, so
// its maximum over a segment or triangle is at a vertex). Serial, in element order: deterministic.
template <int dim>
double GrainSystem<dim>::reachable_boundary_speed(double dt, double grain_speed) const {
  const int np = static_cast<int>(particles.size());
  if (np == 0 || boundaries.n_points() == 0) return 0.0;
  Vec lo = particle_position(0), hi = lo;
  for (int p = 1; p < np; ++p) {
    const Vec x = particle_position(p);
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  periodic_.cover(lo, hi);  // periodic box: a particle meets the walls at its wrapped position
  const double grow = max_radius() + alert_distance() + grain_speed * dt;
  lo.array() -= grow;
  hi.array() += grow;
  const auto& pts = boundaries.points;
  std::vector<double> speed(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) speed[i] = boundaries.velocity_at(boundaries.point_tag[i], pts[i]).norm();
  // distance from the box [blo, bhi] to the grains' box; none along a periodic axis (the walls repeat
  // with the box: a wall that has slid out of the span meets the grains through its images)
  auto box_distance = [&](const Vec& blo, const Vec& bhi) {
    Vec d = Vec::Zero();
    for (int k = 0; k < dim; ++k)
      if (!periodic_.axis[k]) d[k] = std::max({0.0, blo[k] - hi[k], lo[k] - bhi[k]});
    return d.norm();
  };
  double s = 0.0;
  auto consider = [&](const int* idx, int n) {
    double ve = 0.0;
    Vec blo = pts[idx[0]], bhi = pts[idx[0]];
    for (int j = 0; j < n; ++j) {
      ve = std::max(ve, speed[idx[j]]);
      blo = blo.cwiseMin(pts[idx[j]]);
      bhi = bhi.cwiseMax(pts[idx[j]]);
    }
    if (ve > s && box_distance(blo, bhi) <= ve * dt) s = ve;
  };
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const int k = static_cast<int>(i);
    consider(&k, 1);
  }
  for (const auto& e : boundaries.segments) consider(e.data(), 2);
  for (const auto& e : boundaries.triangles) consider(e.data(), 3);
  return s;
}

template <int dim>
void GrainSystem<dim>::update_world_inertia() {
  const std::size_t nb = bodies.size();
  world_inverse_inertia_.resize(nb);
  effective_inverse_mass_.resize(nb);
  const bool implicit_drag = implicit_drag_factor.size() == nb;
  for (std::size_t b = 0; b < nb; ++b) {
    const bool fixed = bodies.fixed[b] != 0;
    effective_inverse_mass_[b] =
        fixed ? 0.0 : bodies.inverse_mass[b] / (implicit_drag ? 1.0 + implicit_drag_factor[b] : 1.0);
    if constexpr (dim == 2) {
      world_inverse_inertia_[b](0, 0) = fixed ? 0.0 : bodies.inverse_inertia[b][0];
    } else {
      if (fixed) {
        world_inverse_inertia_[b].setZero();
      } else {
        const Vec3& ii = bodies.inverse_inertia[b];
        if (ii[0] == ii[1] && ii[1] == ii[2]) {
          world_inverse_inertia_[b] = ii[0] * Eigen::Matrix3d::Identity();
        } else {
          const Eigen::Matrix3d r = bodies.q[b].toRotationMatrix();
          world_inverse_inertia_[b] = r * ii.asDiagonal() * r.transpose();
        }
      }
    }
  }
  // A free cluster with the implicit drag's rotation (implicit_cluster; grain_system.hpp): its generalised mass A =
  // [[m' 1, -[C]x], [[C]x, I + theta dt B]] is block diagonal about x + d, d = C / m', with the inertia J' = I +
  // theta dt B - m' [d]x^T [d]x there (2D: I + theta dt B - m' |d|^2): the contacts and the free velocity see the
  // inverse mass 1 / m' (above) and J'^-1, I the body's inertia in the world frame of this sub-step, B and C those of
  // the step's start (held over its sub-steps, as a and the held force). Only flagged bodies: single grains and dry
  // runs never come here (any_cluster_shift_ false), their arithmetic as before bit for bit.
  any_cluster_shift_ = implicit_drag && implicit_cluster.size() == nb && implicit_cluster_cross.size() == nb &&
                       implicit_cluster_rotation.size() == nb &&
                       std::any_of(implicit_cluster.begin(), implicit_cluster.end(), [](unsigned char c) { return c; });
  if (!any_cluster_shift_) return;
  cluster_shift_.assign(nb, Vec::Zero());
  for (std::size_t b = 0; b < nb; ++b) {
    if (!implicit_cluster[b] || bodies.fixed[b] || bodies.n_particles[b] < 2) {
      implicit_cluster[b] = 0;
      continue;
    }
    const double m_eff = (1.0 + implicit_drag_factor[b]) / bodies.inverse_mass[b];  // m' = m (1 + k)
    const Vec d = implicit_cluster_cross[b] / m_eff;
    cluster_shift_[b] = d;
    if constexpr (dim == 2) {
      const double inertia =
          1.0 / bodies.inverse_inertia[b][0] + implicit_cluster_rotation[b](0, 0) - m_eff * d.squaredNorm();
      world_inverse_inertia_[b](0, 0) = 1.0 / inertia;
    } else {
      const Vec3& ii = bodies.inverse_inertia[b];
      const Eigen::Matrix3d r = bodies.q[b].toRotationMatrix();
      const Eigen::Matrix3d inertia = r * ii.cwiseInverse().asDiagonal() * r.transpose() +
                                      implicit_cluster_rotation[b] -
                                      m_eff * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
      world_inverse_inertia_[b] = inertia.inverse();
    }
  }
}

// A free cluster's contacts between the detection and the set-up (substep): each lever arm from x + d instead of x
// (sign -1: r - d), so that the sweeps, with the inverse mass 1 / m', the inverse inertia J'^-1 and the body's
// velocity at x + d (compute_free_velocity), solve with its generalised mass A exactly; sign +1 puts them back
// (unshift_clusters).
// A wall contact's rb is the wall's velocity, not an arm: only a body's side moves.
template <int dim>
void GrainSystem<dim>::shift_cluster_arms(double sign) {
  const std::size_t nc = contacts_.size();
  for (std::size_t c = 0; c < nc; ++c) {
    const int a = contacts_.body_a[c], b = contacts_.body_b[c];
    if (implicit_cluster[std::size_t(a)]) sweep_[c].ra += sign * cluster_shift_[std::size_t(a)];
    if (b >= 0 && implicit_cluster[std::size_t(b)]) sweep_[c].rb += sign * cluster_shift_[std::size_t(b)];
  }
}

// After the solve (substep): the clusters' contacts' arms back from their centres of mass (the contact arrays read
// them again, copy_solver_data) and each cluster's velocity back to its centre of mass's, v = v_d - w x d.
template <int dim>
void GrainSystem<dim>::unshift_clusters() {
  shift_cluster_arms(1.0);
  contacts_solver_data_stale_ = true;
  for (std::size_t b = 0; b < bodies.size(); ++b)
    if (implicit_cluster[b]) bodies.v[b] -= D::spin_cross(bodies.omega[b], cluster_shift_[b]);
}

template <int dim>
StepReport GrainSystem<dim>::step(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt))
    throw Error("time step must be > 0, got " + std::to_string(dt), "grains step", "");
  if (!(parameters.allowed_overlap >= 0.0 && parameters.allowed_overlap < 1.0))
    throw Error("allowed overlap " + std::to_string(parameters.allowed_overlap) +
                    " of the tolerance is outside [0, 1)",
                "grains solver parameters (contact.allowed_overlap)",
                "the overlap left uncorrected must stay below the tolerance; 0 turns the resting-contact law off");
  if (!(parameters.rest_tolerance > 0.0 && parameters.rest_tolerance <= 1.0))
    throw Error("rest tolerance " + std::to_string(parameters.rest_tolerance) + " of the tolerance is outside (0, 1]",
                "grains solver parameters (contact.rest_tolerance)",
                "the accuracy asked of resting contacts at rest is a fraction of the tolerance, e.g. 0.1 or 1e-4");
  if (!(parameters.rest_speed >= 0.0))
    throw Error("rest speed " + std::to_string(parameters.rest_speed) + " (in tolerance / sub-step) is negative",
                "grains solver parameters (rest_speed)", "use a speed >= 0, e.g. the default 2");
  // θ >= 1 lets a skipped contact keep a residual up to the tolerance, so the checking full sweep
  // fails again and again (docs/performance.md, session 7); the case key has the same range
  if (!(parameters.worklist >= 0.0 && parameters.worklist < 1.0))
    throw Error("worklist threshold " + std::to_string(parameters.worklist) + " of the tolerance is outside [0, 1)",
                "grains solver parameters (contact.worklist)",
                "0 turns the worklist sweeps off (every sweep full); 0.25-0.5 is where they pay");
  if (!(parameters.warm_start_extrapolation >= 0.0 && parameters.warm_start_extrapolation <= 1.0))
    throw Error("warm-start extrapolation " + std::to_string(parameters.warm_start_extrapolation) +
                    " is outside [0, 1]",
                "grains solver parameters (contact.warm_start_extrapolation)",
                "0 starts each solve from the last reactions (the default); 1 extrapolates them linearly");
  if (periodic_.any()) check_wall_motions(periodic_);  // a motion set after the box (grain_system.cpp)
  if (periodic_.any() && !periodic_.lees_edwards) carry_slid_walls(boundaries, periodic_);  // (Lees-Edwards: no walls)
  if (periodic_.lees_edwards) check_lees_edwards(periodic_);  // walls or fixed bodies added after the box
  if (!fixed_motion_.empty() && driven_of_body_.size() != bodies.size()) update_driven_sets();
  if (!driven_sets_.empty() && (parameters.anderson_depth > 0 || parameters.network_solver ||
                                parameters.network_correction || any_rolling_friction()))
    throw Error("a fixed set with free axes is solved by the NLGS sweeps only, without rolling resistance",
                "grains solver parameters (fixed set " + std::to_string(driven_sets_[0].group) + ")",
                "use contact.solver = \"gauss-seidel\" without Anderson mixing and no rolling friction, or impose "
                "the set's velocity on every axis");
  StepReport report;
  const int nt = boundaries.n_tags();
  boundary_impulse_.assign(nt, Vec::Zero());
  boundary_angular_impulse_.assign(nt, Spin::Zero());
  const int n_fixed = n_fixed_groups();
  fixed_impulse_.assign(static_cast<std::size_t>(n_fixed), Vec::Zero());
  fixed_angular_impulse_.assign(static_cast<std::size_t>(n_fixed), Spin::Zero());

  // the walls' clock at the step's start for the sub-step rule too (fixed_motion_speed's windows, a free
  // set's images: the shift s(t)); after a load it was not restored (not in the checkpoint)
  boundaries.time = time;
  int n = parameters.min_substeps;
  if (!particles.radius.empty()) {
    const double v_grains = std::max(max_grain_speed(), fixed_motion_speed(dt)) + gravity.norm() * dt;
    double v_max = v_grains + reachable_boundary_speed(dt, v_grains);
    if (periodic_.lees_edwards && periodic_.shear_rate != 0.0) {
      // Lees-Edwards box: the images across the y faces are bodies too, moving at v -+ gamma_dot L_y
      // e_x (a box started from rest, not on the affine field: its grains at rest, their images at
      // gamma_dot L_y). The rule counts the speeds of the images of the bodies that can come within
      // the contact reach (2 r_max + alert) of a y face during the step, as it counts the bodies'.
      const double y_lo = periodic_.lo[1], y_hi = periodic_.hi[1], jump = periodic_.jump_speed();
      // (A fixed body's velocity may be imposed from within the step: its images count its motion's speed.)
      const double near = 2.0 * max_radius() + alert_distance() + v_grains * dt;
      const double v_imposed = fixed_motion_.empty() ? 0.0 : fixed_motion_speed(dt);
      double v_images = 0.0;
      for (std::size_t b = 0; b < bodies.size(); ++b) {
        const double y = bodies.x[b][1], e = bodies.extent[b];
        const double extra = bodies.omega[b].norm() * e + (bodies.fixed[b] ? v_imposed : 0.0);  // spin, motion
        if (y_hi - y < near + e) v_images = std::max(v_images, (bodies.v[b] - jump * Vec::Unit(0)).norm() + extra);
        if (y - y_lo < near + e) v_images = std::max(v_images, (bodies.v[b] + jump * Vec::Unit(0)).norm() + extra);
      }
      v_max = std::max(v_max, v_images + gravity.norm() * dt);
    }
    n = std::max(n, static_cast<int>(std::ceil(parameters.substep_factor * v_max * dt / min_radius())));
  }
  n = std::max(n, 1);
  const double h = dt / n;
  // A halving subdivides this sub-step to help the solve; it does not change the dynamics asked of
  // it: overlaps past the allowed one are corrected at the speed an unhalved sub-step asks, and
  // "at rest" is judged over this h (setup_contacts, substep; docs/grains.md, "Halving").
  nominal_h_ = h;

  // advance(h, depth): one sub-step of h, replaced by two of h/2 if it does not converge.
  auto advance = [&](auto&& self, double hh, int depth) -> void {
    save_state(saved_);
    double residual = 0.0;
    const bool ok = substep(hh, report, residual);
    if (ok || depth >= parameters.max_halvings) {
      // only an accepted attempt's residual is reported (a rejected one is redone as two halves)
      report.max_interpenetration = std::max(report.max_interpenetration, residual);
      if (!ok) {
        report.converged = false;
        std::ostringstream m;
        m << "grains: contact solver did not converge at t = " << time << " s even with sub-step " << hh
          << " s after " << depth << " halvings; continuing with the unconverged solution";
        log::warning(m.str());
      }
      accumulate_boundary_impulses(hh);
      if (!fixed_impulse_.empty()) accumulate_fixed_impulses();
      if (periodic_.lees_edwards) accumulate_stress();
      integrate_positions(hh);
      store_warm_start(hh);
      ++report.n_substeps;
      return;
    }
    restore_state(saved_);
    // Keep the rejected attempt's reactions as the warm start of the first half: its sweeps got the
    // impulses most of the way (a deep resting column converges slowly, not wrongly), and the state
    // is the same one, so the retry restarts from them instead of from the older cache.
    store_warm_start(hh, false);
    ++report.n_halvings;
    std::ostringstream m;
    m << "grains: contact solver did not converge in " << parameters.max_iterations << " iterations at t = "
      << time << " s; halving the sub-step to " << hh / 2 << " s";
    log::debug(m.str());  // counted in StepReport::n_halvings (the monitors' "halvings" column)
    self(self, hh / 2, depth + 1);
    self(self, hh / 2, depth + 1);
  };
  const double t0 = time;
  boundaries.time = t0;  // the walls' clock restarts from the step's every step: no drift, nothing to save
  if (periodic_.lees_edwards) stress_impulse_.setZero();
  for (int i = 0; i < n; ++i) advance(advance, h, 0);
  time = t0 + dt;
  wrap_positions();  // periodic box (grain_system.cpp)
  if (periodic_.lees_edwards) {
    double dt_volume = dt;  // dt L_x L_y (L_z), in that order: every axis is periodic (check_lees_edwards)
    for (int k = 0; k < dim; ++k) dt_volume *= periodic_.hi[k] - periodic_.lo[k];
    contact_stress_ = stress_impulse_ / dt_volume;
  }

  for (int t = 0; t < nt; ++t) {
    boundaries.tag_force[t] = boundary_impulse_[t] / dt;
    boundaries.tag_torque[t] = boundary_angular_impulse_[t] / dt;
  }
  fixed_force.resize(fixed_impulse_.size());
  fixed_torque.resize(fixed_impulse_.size());
  for (std::size_t g = 0; g < fixed_impulse_.size(); ++g) {
    fixed_force[g] = fixed_impulse_[g] / dt;
    fixed_torque[g] = fixed_angular_impulse_[g] / dt;
  }
  report.n_contacts = static_cast<int>(contacts_.size());
  int active = 0;
  for (std::size_t c = 0; c < contacts_.size(); ++c) active += contacts_.impulse[c][0] > 0;
  report.n_active_contacts = active;
  return report;
}

template <int dim>
bool GrainSystem<dim>::substep(double h, StepReport& report, double& residual) {
  boundaries.begin_substep(h);  // wall velocities of this sub-step (a motion that ends within it)
  last_h_ = h;
  update_world_inertia();
  const double tol = parameters.tolerance_absolute > 0 ? parameters.tolerance_absolute
                                                        : parameters.tolerance_relative * min_radius();
  // At rest: every body slower than rest_speed tol / h0 at the start of the sub-step, and every wall
  // within the alert distance of a grain too (then resting contacts are asked rest_tolerance, the
  // sweeps are not over-relaxed, and an unmet resting test is accepted on the ordinary one;
  // solve_contacts). A wall counts as a body: a pile touching a mixer's blade or a turning drum is
  // driven, not at rest, even while its grains are still slow (the sub-step the blade reaches it; a
  // wall sliding under grains that others hold). Over h0, the step's nominal sub-step, not the halved
  // h: being at rest is a property of the state, and with h the threshold would double per halving,
  // turning a moving pile into a resting one (at 14 halvings, 16384 times the speed).
  const double rest_threshold = parameters.rest_speed * tol / nominal_h_;
  const double grain_speed = max_grain_speed(true);  // fixed bodies count as walls do, below
  compute_free_velocity(h);
  begin_fixed_motions(h);  // fixed sets' motions and free velocities (fixed_sets.cpp)
  detect_contacts(alert_distance());
  at_rest_ = grain_speed < rest_threshold;
  if (at_rest_) {
    bool moving = false;
    for (int t = 0; t < boundaries.n_tags(); ++t)
      moving = moving || boundaries.tag_velocity[t] != Vec::Zero() ||
               boundaries.tag_angular_velocity[t] != Spin::Zero();
    if (moving) {
      double wall_speed = 0.0;
      for (std::size_t c = 0; c < contacts_.size(); ++c)
        if (contacts_.body_b[c] < 0) wall_speed = std::max(wall_speed, sweep_[c].rb.norm());  // the wall's velocity
      at_rest_ = wall_speed < rest_threshold;
    }
    if (at_rest_) at_rest_ = fixed_contact_speed() < rest_threshold;
    if (at_rest_ && periodic_.lees_edwards && !(std::abs(periodic_.jump_speed()) < rest_threshold)) {
      // the images slide past at gamma_dot L_y: a pair touching across a y face is driven, as by a wall
      const double half = 0.5 * (periodic_.hi[1] - periodic_.lo[1]);
      for (std::size_t c = 0; c < contacts_.size() && at_rest_; ++c)
        if (contacts_.kind[c] == ContactKind::particle &&
            std::abs(particle_position(contacts_.particle[c])[1] - particle_position(contacts_.other[c])[1]) > half)
          at_rest_ = false;
    }
  }
  if (any_cluster_shift_) shift_cluster_arms(-1.0);  // free clusters' arms from x + d (update_world_inertia)
  setup_contacts(h, tol);
  setup_driven_contacts();  // fixed sets with free axes (fixed_sets.cpp)
  const int it = solve_contacts(h, tol, report, residual);
  if (any_cluster_shift_) unshift_clusters();
  finish_driven_sets();
  return it <= parameters.max_iterations;
}

template <int dim>
void GrainSystem<dim>::compute_free_velocity(double h) {
  const long nb = static_cast<long>(bodies.size());
#pragma omp parallel for schedule(static) if (nb > parallel_threshold)
  for (long b = 0; b < nb; ++b) {
    if (bodies.fixed[b]) continue;
    if (takes_cluster_path(std::size_t(b))) {
      // A free cluster with the implicit drag's rotation (update_world_inertia): the rigid body of mass m' and inertia
      // J' about x + d. Its velocity there, v_d = v + w x d, gets h f / m', f = m g + F the weight and the fluid's
      // force (m' (g + F_h / m), F_h the held force (F - k m g) / (1 + k)), and w gets h J'^-1 (T - d x f) (T the
      // fluid's torque about x, unheld, and the gyroscopic term): A dV = h (G + F) solved exactly. The solve keeps
      // v_d; unshift_clusters gives the centre of mass's back.
      const Vec& d = cluster_shift_[std::size_t(b)];
      bodies.v[b] += D::spin_cross(bodies.omega[b], d);
      const Vec acceleration = gravity + bodies.inverse_mass[b] * bodies.force[b];  // f / m'
      bodies.v[b] += h * acceleration;
      const Vec f = acceleration / effective_inverse_mass_[b];
      Spin dw = world_inverse_inertia_[b] * Spin(bodies.torque[b] - D::cross_to_spin(d, f));
      if constexpr (dim == 3) {
        const Vec3& ii = bodies.inverse_inertia[b];
        if (!(ii[0] == ii[1] && ii[1] == ii[2])) {
          const Eigen::Matrix3d r = bodies.q[b].toRotationMatrix();
          const Vec3 lb = (r.transpose() * bodies.omega[b]).cwiseQuotient(ii);
          dw -= world_inverse_inertia_[b] * bodies.omega[b].cross(r * lb);
        }
      }
      bodies.omega[b] += h * dw;
      continue;
    }
    bodies.v[b] += h * (gravity + bodies.inverse_mass[b] * bodies.force[b]);
    Spin dw = world_inverse_inertia_[b] * bodies.torque[b];
    if constexpr (dim == 3) {
      const Vec3& ii = bodies.inverse_inertia[b];
      if (!(ii[0] == ii[1] && ii[1] == ii[2])) {
        // gyroscopic term -w x (I w), explicit
        const Eigen::Matrix3d r = bodies.q[b].toRotationMatrix();
        const Vec3 wb = r.transpose() * bodies.omega[b];
        const Vec3 lb = wb.cwiseQuotient(ii);
        dw -= world_inverse_inertia_[b] * bodies.omega[b].cross(r * lb);
      }
    }
    bodies.omega[b] += h * dw;
  }
}

template <int dim>
void GrainSystem<dim>::integrate_positions(double h) {
  const long nb = static_cast<long>(bodies.size());
  bool finite = true;
  const bool rotating = !driven_sets_.empty() && move_rotating_sets(h);  // rigid rotations (fixed_sets.cpp)
#pragma omp parallel for schedule(static) reduction(&& : finite) if (nb > parallel_threshold)
  for (long b = 0; b < nb; ++b) {
    bodies.x[b] += h * bodies.v[b];
    bodies.q[b] = integrate_orientation(bodies.q[b], bodies.omega[b], h);
    finite = finite && bodies.v[b].allFinite() && bodies.omega[b].allFinite();
  }
  if (rotating) place_rotating_sets(h);
  if (!finite)
    throw divergence_of(bodies, "grain velocities became NaN or infinite at t = " + std::to_string(time), "grains",
                        "check the external forces and the time step");
  boundaries.advance(h);
}

template <int dim>
void GrainSystem<dim>::store_warm_start(double h, bool accepted) {
  const std::size_t nc = contacts_.size();
  if (parameters.warm_start_extrapolation > 0.0) {
    // the extrapolated warm start's history (setup_contacts): an accepted sub-step's cache becomes the
    // older one, unless it was a rejected attempt's (cache_h_ = 0), whose reactions are those of a
    // sub-step that was redone: then and after a rejection there is no older cache to extrapolate from
    if (accepted && cache_h_ > 0.0) {
      older_key_.swap(cache_key_);
      older_force_.swap(cache_force_);
      older_h_ = cache_h_;
    } else {
      older_key_.clear();
      older_force_.clear();
      older_h_ = 0.0;
    }
    cache_h_ = accepted ? h : 0.0;
  } else {
    older_key_.clear();
    older_force_.clear();
    cache_h_ = older_h_ = 0.0;
  }
  cache_key_.assign(contacts_.key.begin(), contacts_.key.end());
  cache_force_.resize(nc);
  std::fill(particles.n_contacts.begin(), particles.n_contacts.end(), 0);
  if (rolling_active_) {
    cache_moment_.resize(nc);
    for (std::size_t c = 0; c < nc; ++c)
      cache_moment_[c] = roll_[c].limit > 0.0 ? Spin(roll_couple(sweep_[c].frame, roll_[c].impulse) / h) : Spin::Zero();
  } else {
    cache_moment_.clear();
  }
  for (std::size_t c = 0; c < nc; ++c) {
    cache_force_[c] = product(sweep_[c].frame, contacts_.impulse[c]) / h;
    // counted without a branch on p_n > 0 (half the contacts of a pile are active, in no predictable
    // order); the kind's branch is predictable (walls are few)
    const int active = contacts_.impulse[c][0] > 0;
    particles.n_contacts[contacts_.particle[c]] += active;
    if (contacts_.kind[c] == ContactKind::particle) particles.n_contacts[contacts_.other[c]] += active;
  }
}

template <int dim>
void GrainSystem<dim>::accumulate_boundary_impulses(double) {
  const std::size_t nc = contacts_.size();
  for (std::size_t c = 0; c < nc; ++c) {
    if (contacts_.body_b[c] >= 0) continue;
    const int t = contacts_.tag[c];
    const Vec on_wall = -product(sweep_[c].frame, contacts_.impulse[c]);
    boundary_impulse_[t] += on_wall;
    boundary_angular_impulse_[t] += D::cross_to_spin(contacts_.point[c] - boundaries.tag_centre[t], on_wall);
    if (rolling_active_ && roll_[c].limit > 0.0)  // the rolling couple's reaction on the wall
      boundary_angular_impulse_[t] -= roll_couple(sweep_[c].frame, roll_[c].impulse);
  }
}

// What a sub-step can change before it is accepted or redone (step's advance): the velocities (free
// velocity, warm start, sweeps) and the walls (begin_substep). Not the positions and orientations
// (integrate_positions runs only once a sub-step is accepted), nor the warm-start cache (only
// store_warm_start writes it, and a redone sub-step overwrites all of it right after the restore,
// with the rejected attempt's reactions): saving those copied about 2 MB per sub-step for nothing
// on the resting 1e4-sphere pile (docs/performance.md, session 11).
template <int dim>
void GrainSystem<dim>::save_state(SavedState& s) const {
  s.v = bodies.v;
  s.omega = bodies.omega;
  s.boundaries = boundaries;
}

template <int dim>
void GrainSystem<dim>::restore_state(const SavedState& s) {
  bodies.v = s.v;
  bodies.omega = s.omega;
  boundaries = s.boundaries;
}

template class GrainSystem<2>;
template class GrainSystem<3>;

}  // namespace grainflow::grains