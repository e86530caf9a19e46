// Fixed sets' motions (GrainSystem::set_fixed_motion; docs/grains.md, "Fixed sets: motion times,
// free directions"): motion windows, and sets with free, load-controlled directions ("driven" sets,
// LMGC90's driven degrees of freedom: chosen velocity components imposed, the others free).
//
// A driven set moves as one rigid body along its free axes, solved implicitly in the contact solve
// (NSCD: a plate pressed by a load on a jammed layer has the contact impulses and its velocity as
// unknowns of one problem, which no explicit update of the plate can solve). Its bodies stay separate
// bodies (a plate spanning a periodic box would be one body longer than the period allows), all
// fixed as before for the detection, the force report and the set-up; in the sweep records every
// contact of the set is a contact of its first body (the set's "representative"), which alone gets
// the inverse mass 1/M, with no rotation, and whose velocity changes only along the free axes (the
// sweep's masked update, solver.cpp: the Delassus blocks here are those of the projected inverse
// mass, W = H_o M_o^-1 H_o^T + (1/M) F^T P F, P the free axes' projector). After the solve its
// velocity is copied to the set's other bodies, so they move together bit for bit.
#include <algorithm>
#include <cmath>
#include <string>

#include "grainflow/core/error.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/grains/products.hpp"

namespace grainflow::grains {

namespace {
const char* axis_name(int k) { return k == 0 ? "x" : k == 1 ? "y" : "z"; }
}  // namespace

template <int dim>
void GrainSystem<dim>::set_fixed_motion(int group, const FixedMotion& motion) {
  const std::string where = "fixed group " + std::to_string(group);
  if (group < 0 || group > 254) throw Error("fixed group " + std::to_string(group) + " is outside [0, 254]", where, "");
  bool has_body = false;
  for (const unsigned char f : bodies.fixed) has_body = has_body || f == group + 1;
  if (!has_body)
    throw Error("the fixed group has no body", where, "put the set's bodies in the group first (set_fixed_group)");
  if (!(motion.mass >= 0.0) || !std::isfinite(motion.mass))
    throw Error("mass " + std::to_string(motion.mass) + " is not >= 0", where,
                "give the set's mass in kg (kg/m in 2D), or 0 for the sum of its grains' masses");
  if (!(motion.end > motion.start))
    throw Error("the motion's end is not after its start", where, "give motion_end > motion_start");
  if (motion.any_free() && motion.angular_velocity != Spin::Zero())
    throw Error("a set with free axes has an angular velocity", where,
                "a set with free axes moves as one body without rotation: remove its angular_velocity");
  if (!motion.any_free() && (motion.load != Vec::Zero() || motion.mass != 0.0))
    throw Error("a load or a mass is given to a set with no free axis", where,
                "give the axes along which the set is free (free), or remove load and mass");
  if (fixed_motion_.size() <= std::size_t(group)) {
    fixed_motion_.resize(std::size_t(group) + 1);
    fixed_motion_set_.resize(std::size_t(group) + 1, 0);
  }
  fixed_motion_[std::size_t(group)] = motion;
  fixed_motion_set_[std::size_t(group)] = 1;
  check_fixed_motions(periodic_);
  update_driven_sets();
}

template <int dim>
void GrainSystem<dim>::check_fixed_motions(const PeriodicBox<dim>& box) const {
  for (std::size_t g = 0; g < fixed_motion_.size(); ++g) {
    if (!fixed_motion_set_[g]) continue;
    for (int k = 0; k < dim; ++k)
      if (fixed_motion_[g].free[k] && box.axis[k])
        throw Error(std::string("the set is free along ") + axis_name(k) + ", which is periodic",
                    "fixed group " + std::to_string(g),
                    std::string("a set free along a periodic axis is not supported (its bodies wrap one by one): "
                                "impose its velocity along ") +
                        axis_name(k) + ", or make the box not periodic along it");
  }
}

template <int dim>
void GrainSystem<dim>::update_driven_sets() {
  driven_sets_.clear();
  driven_of_body_.assign(bodies.size(), -1);
  for (std::size_t g = 0; g < fixed_motion_.size(); ++g) {
    if (!fixed_motion_set_[g] || !fixed_motion_[g].any_free()) continue;
    DrivenSet d;
    d.group = int(g);
    double mass = 0.0;
    for (std::size_t b = 0; b < bodies.size(); ++b)
      if (bodies.fixed[b] == g + 1) {
        d.members.push_back(int(b));
        driven_of_body_[b] = int(driven_sets_.size());
        mass += bodies.inverse_mass[b] > 0.0 ? 1.0 / bodies.inverse_mass[b] : 0.0;
      }
    if (fixed_motion_[g].mass > 0.0) mass = fixed_motion_[g].mass;
    if (!(mass > 0.0))
      throw Error("the set's mass is 0", "fixed group " + std::to_string(g), "give its mass (mass)");
    d.inverse_mass = 1.0 / mass;
    for (int k = 0; k < dim; ++k) d.free_mask[k] = fixed_motion_[g].free[k] ? 1.0 : 0.0;
    driven_sets_.push_back(std::move(d));
  }
}

template <int dim>
typename GrainSystem<dim>::Vec GrainSystem<dim>::fixed_set_position(int group) const {
  Vec sum = Vec::Zero();
  int n = 0;
  for (std::size_t b = 0; b < bodies.size(); ++b)
    if (bodies.fixed[b] == group + 1) sum += bodies.x[b], ++n;
  return n > 0 ? Vec(sum / n) : Vec::Zero();
}

template <int dim>
typename GrainSystem<dim>::Vec GrainSystem<dim>::fixed_set_velocity(int group) const {
  for (std::size_t b = 0; b < bodies.size(); ++b)
    if (bodies.fixed[b] == group + 1) return bodies.v[b];
  return Vec::Zero();
}

// A driven set's external force: its load plus its bodies' bodies.force (the fluid coupling's held
// force on the set's grains; 0 in a dry run), and its inverse mass in the contacts, 1 / (M (1 + k)) with
// k its bodies' implicit_drag_factor (the coupling's implicit drag on the set, the same on each body).
template <int dim>
typename GrainSystem<dim>::Vec GrainSystem<dim>::driven_load(const DrivenSet& d) const {
  Vec load = fixed_motion_[std::size_t(d.group)].load;
  for (const int b : d.members) load += bodies.force[std::size_t(b)];
  return load;
}

template <int dim>
double GrainSystem<dim>::driven_inverse_mass(const DrivenSet& d) const {
  const auto rep = std::size_t(d.members[0]);
  return implicit_drag_factor.size() == bodies.size() ? d.inverse_mass / (1.0 + implicit_drag_factor[rep])
                                                      : d.inverse_mass;
}

// The imposed velocities over the coming sub-step [t, t + h]: the motion's velocity times the part of
// the sub-step inside [start, end] (1 exactly when all of it is), so that the set moves by
// velocity x (time inside the window); a driven set's free axes get v* = v + h (g + F/M).
template <int dim>
double GrainSystem<dim>::fixed_motion_speed(double dt) const {
  if (fixed_motion_.empty()) return 0.0;
  const double t = boundaries.time;
  double s = 0.0;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const FixedMotion* const motion = fixed_motion(int(bodies.fixed[b]) - 1);
    if (!motion) continue;
    const FixedMotion& m = *motion;
    const bool moves = m.start < t + dt && m.end > t;  // the window overlaps the step
    const int d = driven_of_body_.size() == bodies.size() ? driven_of_body_[b] : -1;
    if (d < 0) {
      if (moves) s = std::max(s, m.velocity.norm() + m.angular_velocity.norm() * bodies.extent[b]);
      continue;
    }
    const DrivenSet& set = driven_sets_[std::size_t(d)];
    const Vec load = driven_load(set);
    Vec v = bodies.v[b];  // its free components; the imposed ones at their speed if it moves
    for (int k = 0; k < dim; ++k)
      v[k] = m.free[k] ? std::abs(v[k]) + dt * std::abs(set.inverse_mass * load[k]) : (moves ? std::abs(m.velocity[k]) : 0.0);
    s = std::max(s, v.norm());
  }
  return s;
}

template <int dim>
void GrainSystem<dim>::begin_fixed_motions(double h) {
  if (fixed_motion_.empty()) return;
  if (driven_of_body_.size() != bodies.size()) update_driven_sets();
  const double t = boundaries.time;
  // the part of the sub-step [t, t + h] inside a motion's window (1 for a sub-step wholly inside it)
  auto fraction_of = [&](const FixedMotion& m) {
    const double lo = std::max(m.start, t), hi = std::min(m.end, t + h);
    return lo <= t && hi >= t + h ? 1.0 : std::max(0.0, hi - lo) / h;
  };
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const FixedMotion* const motion = fixed_motion(int(bodies.fixed[b]) - 1);
    if (!motion || driven_of_body_[b] >= 0) continue;
    const FixedMotion& m = *motion;
    const double fraction = fraction_of(m);
    bodies.v[b] = fraction * m.velocity;
    bodies.omega[b] = fraction * m.angular_velocity;
  }
  for (const DrivenSet& d : driven_sets_) {
    const FixedMotion& m = fixed_motion_[std::size_t(d.group)];
    const Vec load = driven_load(d);
    Vec v = bodies.v[std::size_t(d.members[0])];
    for (int k = 0; k < dim; ++k)
      v[k] = m.free[k] ? v[k] + h * (gravity[k] + d.inverse_mass * load[k]) : fraction_of(m) * m.velocity[k];
    for (const int b : d.members) {
      bodies.v[std::size_t(b)] = v;
      bodies.omega[std::size_t(b)] = Spin::Zero();
    }
  }
}

template <int dim>
void GrainSystem<dim>::setup_driven_contacts() {
  if (driven_sets_.empty()) return;
  const std::size_t nb = bodies.size();
  driven_mask_.assign(nb, Vec::Ones());
  for (const DrivenSet& d : driven_sets_) {
    driven_mask_[std::size_t(d.members[0])] = d.free_mask;
    effective_inverse_mass_[std::size_t(d.members[0])] = driven_inverse_mass(d);
  }
  // the velocity change of the contact point of (free) body o at lever arm r per unit impulse e
  auto response = [&](int o, const Vec& r, const Vec& e) -> Vec {
    return effective_inverse_mass_[std::size_t(o)] * e +
           D::spin_cross(Spin(world_inverse_inertia_[std::size_t(o)] * D::cross_to_spin(r, e)), r);
  };
  for (std::size_t c = 0; c < sweep_.size(); ++c) {
    SweepHead& hd = sweep_head_[c];
    const bool on_a = driven_of_body_[std::size_t(hd.a)] >= 0;
    const bool on_b = hd.b >= 0 && driven_of_body_[std::size_t(hd.b)] >= 0;
    if (!on_a && !on_b) continue;  // (two fixed bodies make no contact, nor a fixed body and a wall)
    const DrivenSet& d = driven_sets_[std::size_t(driven_of_body_[std::size_t(on_a ? hd.a : hd.b)])];
    const int rep = d.members[0];
    const double inverse_mass = effective_inverse_mass_[std::size_t(rep)];
    SweepContact& k = sweep_[c];
    const typename ContactSet<dim>::Frame& f = k.frame;
    typename ContactSet<dim>::Frame w;
    for (int l = 0; l < dim; ++l) {
      const Vec e = f.col(l);
      const Vec du = (on_a ? response(hd.b, k.rb, e) : response(hd.a, k.ra, e)) +
                     Vec(inverse_mass * e.cwiseProduct(d.free_mask));
      w.col(l) = f.transpose() * du;
    }
    k.w_nn = w(0, 0);
    k.w_tn = w.template block<dim - 1, 1>(1, 0);
    const typename ContactSet<dim>::TangentMat wtt = w.template block<dim - 1, dim - 1>(1, 1);
    k.w_tt_inverse = wtt.determinant() > 0 ? typename ContactSet<dim>::TangentMat(wtt.inverse())
                                           : ContactSet<dim>::TangentMat::Zero();
    // the warm start's impulse on the set (the set-up gave it to the other body only)
    const Vec pw = f * k.impulse;
    bodies.v[std::size_t(rep)] += (on_a ? 1.0 : -1.0) * inverse_mass * pw.cwiseProduct(d.free_mask);
    (on_a ? hd.a : hd.b) = rep;
  }
}

template <int dim>
void GrainSystem<dim>::finish_driven_sets() {
  for (const DrivenSet& d : driven_sets_) {
    const Vec v = bodies.v[std::size_t(d.members[0])];
    for (const int b : d.members) bodies.v[std::size_t(b)] = v;
  }
}

template class GrainSystem<2>;
template class GrainSystem<3>;

}  // namespace grainflow::grains
