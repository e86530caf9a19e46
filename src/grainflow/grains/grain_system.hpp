#pragma once
// GrainSystem<dim>: rigid bodies made of disks (2D) or spheres (3D), boundaries, and the
// non-smooth contact dynamics (Moreau-Jean) step.
//
// Bodies carry the dynamics (centre of mass x, velocity v, spin omega, orientation q, inverse mass
// and inverse principal inertia in the body frame). Particles are what touches and what is output:
// a body index, an offset in the body frame, a radius and a material. A single grain is a body with
// one particle at offset 0; a rigid cluster is one body with several particles.
//
// Masses: 3D m = rho (4/3) pi r^3; 2D m = rho pi r^2 (per metre of depth, rho in kg/m^3).
// Clusters: mass, centre of mass and inertia are the sums over the member disks/spheres (parallel
// axis theorem). Overlap between members is double counted: a cluster is treated as the union of
// its members' masses, so members that overlap much make it denser than rho where they overlap.
//
// The step (see step()): Moreau-Jean time stepping with a non-linear Gauss-Seidel (NLGS) over the
// contacts; Jean 1999 (CMAME 177), Radjai & Richefeu 2009 (Mech. Mater. 41), seed "Contact Solver".
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iosfwd>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "grainflow/core/error.hpp"
#include "grainflow/core/types.hpp"
#include "grainflow/grains/boundaries.hpp"
#include "grainflow/grains/contacts.hpp"
#include "grainflow/grains/network_correction.hpp"
#include "grainflow/grains/network_solver.hpp"

namespace grainflow::grains {

template <int dim>
struct Bodies {
  using D = Dim<dim>;
  using Vec = typename D::Vec;
  using Spin = typename D::Spin;
  using Orientation = typename D::Orientation;

  std::vector<Vec> x;             // centre of mass [m]
  std::vector<Vec> v;             // velocity [m/s]
  std::vector<Spin> omega;        // angular velocity [rad/s] (world frame)
  std::vector<Orientation> q;     // body frame -> world frame
  std::vector<double> inverse_mass;      // 1/m [1/kg] (0 for fixed bodies)
  std::vector<Spin> inverse_inertia;     // principal 1/I in the body frame [1/(kg m^2)] (0 if fixed)
  std::vector<Vec> force;         // external force [N] held over the sub-steps (fluid coupling)
  std::vector<Spin> torque;       // external torque [N m] held over the sub-steps
  // 0: a free body; else a fixed (kinematic) body, which keeps its v and omega whatever the forces
  // and contacts (inverse mass and inertia 0 in the solver), the value 1 + its fixed group (the force
  // report: GrainSystem::fixed_force). In checkpoints.
  std::vector<unsigned char> fixed;
  std::vector<int> first_particle, n_particles;  // particles of a body are contiguous
  std::vector<double> extent;     // largest |offset| + radius of its particles [m]

  std::size_t size() const { return x.size(); }
};

template <int dim>
struct Particles {
  using Vec = typename Dim<dim>::Vec;
  std::vector<int> body;
  std::vector<Vec> offset;     // centre in the body frame [m]
  std::vector<double> radius;  // [m]
  std::vector<int> material;
  std::vector<int> n_contacts;  // contacts with p_n > 0 at the last sub-step (output)
  std::size_t size() const { return body.size(); }
};

// Parameters of the NSCD step. Defaults follow MigFlow's practice (DESIGN.md).
struct SolverParameters {
  double tolerance_relative = 1e-6;  // convergence: max predicted interpenetration < this * r_min
  double tolerance_absolute = 0.0;   // if > 0, used instead of the relative tolerance [m]
  // Residual: true: the interpenetration and, for contacts that push (p_n > 0), the gap they open
  // |g + h u_n|; false: the interpenetration max(0, -(g + h u_n)) only (MigFlow's criterion).
  bool strict_residual = true;
  // Resting contacts (solve_contacts, docs/grains.md): an overlap smaller than allowed_overlap *
  // tolerance is not corrected; such a contact only has to stop approaching (u_n >= 0, Moreau's
  // velocity Signorini), and one that pushes must keep h |u_n| below the tolerance, below
  // rest_tolerance * tolerance when the system is at rest (every body, and every wall within the
  // alert distance of a grain, slower than rest_speed * tolerance / h0 at the start of the sub-step,
  // h0 the step's sub-step before any halving). A deeper overlap is corrected down to the allowed one. The
  // largest interpenetration stays below the tolerance in every unhalved sub-step; in halved ones an
  // overlap past the allowed one is corrected at the unhalved rate and may exceed it for a while
  // (docs/grains.md, "Halving"). 0: every overlap is corrected within the
  // sub-step (u_n >= -g/h, the gap law). allowed_overlap in [0, 1), rest_tolerance in (0, 1].
  double allowed_overlap = 0.5;
  double rest_tolerance = 0.1;
  double rest_speed = 2.0;
  bool symmetric_sweeps = false;     // alternate forward and backward NLGS sweeps (not faster on piles)
  // Over-relaxation factor w of the normal update, p_n <- max(0, p_n - w (u_n + g/h) / W_nn)
  // (projected SOR, convergent for 0 < w < 2 on the frictionless problem), used only by a solve
  // still unconverged after relaxation_delay plain sweeps, and never in a sub-step that starts at
  // rest (every body and wall near a grain slower than rest_speed tol / h0: plain sweeps bring a
  // resting pile to exact rest); its last sweeps are plain again (w = 1) so that the converged state is checked as it is.
  // 1: plain NLGS throughout. 1.5 from the first sweep (the default, as contact.relaxation's since
  // session 7): 1.29 times fewer sweeps (1.18 times less CPU) on the 1 s, 1e4-sphere settling
  // benchmark (20429 -> 15870 with the resting-contact law; 1.58 times fewer in its compaction, the
  // first 0.1 s); w = 1.6 does a little better there (14349), w = 1.7 is 2.6 times worse than plain on
  // the compaction (docs/performance.md, session 6). Every example was remeasured with 1.5 before it
  // became the default, with no tested bound or conclusion changed (their READMEs); the tetrominoes
  // of examples/tetris-2d are the exception on cost (1.5 times more sweeps, the same CPU).
  double relaxation = 1.5;
  int relaxation_delay = 0;
  // Anderson acceleration (Anderson 1965; Walker & Ni 2011, SIAM J. Numer. Anal. 49) of the NLGS
  // sweep seen as a fixed-point map p <- G(p) on the impulses: after anderson_delay plain sweeps,
  // every second sweep's output is replaced by the combination of the last anderson_depth + 1
  // outputs whose residuals G(p) - p have the least norm, projected on the cones. The convergence
  // test is the plain one: a solve stops only after a sweep whose residual, read contact by contact
  // before its update, is below the tolerance, and keeps that sweep's output. 0 (default): off.
  // Depth 5, delay 3: 2.2 times fewer sweeps and 1.4 times less CPU on the 1e4-sphere settling
  // benchmark with the gap law, before the skipping of open contacts (56519 -> 25801 sweeps; since
  // then about the CPU of plain sweeps, more than the default's: docs/performance.md), 4 times fewer sweeps on the
  // 150-disk pile of test_restart.cpp; not the default: a resting 5-grain stack keeps velocities up to tol / h
  // (test_rest.cpp asserts 1e-6 m/s; the over-relaxation avoids that by plain sweeps at rest).
  int anderson_depth = 0;
  int anderson_delay = 10;
  // Skip, within each solve, the updates of open contacts that provably stay open (p_n = 0 and a
  // predicted gap that the velocity changes of their bodies so far cannot have closed; see
  // solve_contacts). The iterates are those of the plain sweeps, bit for bit, so this is a pure
  // speed switch: not in checkpoints, and StepReport::n_contact_updates counts the updates done.
  // Ignored with Anderson mixing.
  bool skip_open_contacts = true;
  // Worklist sweeps (solve_contacts; case key contact.worklist): after a solve's first sweep, a sweep
  // updates only the contacts whose bodies' velocities may have changed, since the contact's last
  // update, by more than worklist * tolerance / h (a bound summed over the updates, as for the open
  // contacts), or whose own last update left a residual above worklist * tolerance; once such a
  // sweep meets the convergence test, a full sweep checks every contact, and only a full sweep that
  // meets the test ends the solve (the accepted state meets the criterion of the plain sweeps).
  // 0: every sweep is full (the default until session 10). Changes the iterates: in checkpoints (a version 5
  // or 6 checkpoint, written before the key, is read with 0). Ignored with Anderson
  // mixing, the network solver and skip_open_contacts off. 0.5 with relaxation 1.5: 1.20-1.26 times less
  // CPU on the 1e4-sphere settling benchmark (13557 sweeps and 2.19e8 contact updates against 15870 and
  // 3.53e8), 1.26 times with session 8's sweep records (a skipped contact costs its 16-byte header);
  // with plain sweeps no gain in session 7 (more sweeps, a partial sweep walked every contact's data);
  // values near 1 make the checking sweep fail more often (docs/performance.md, session 7). The
  // default since session 10 (2026-12-14): 0.5, 1.15-1.31 times less CPU on that benchmark side by
  // side (two pairs, load 5-9; docs/performance.md).
  double worklist = 0.5;
  // Skin of the Verlet list of the detection, relative to r_min: the cell grid is built, and the
  // particle pairs within alert + skin (particle-wall pairs: alert + 4 skin) listed, only when a
  // grain or a wall may have moved far enough since the last build for a pair outside the list to
  // have come within the alert distance; each sub-step tests only the listed pairs. The contacts
  // are exactly those of a full detection, in the same order, so this is a pure speed switch (not
  // in checkpoints). <= 0: a full detection every sub-step. See neighbours.cpp.
  double verlet_skin_relative = 0.5;
  // Whole-network accelerator (network_solver.hpp; case key contact.solver = "apgd"): a solve still
  // unconverged after network_delay NLGS sweeps runs up to network_iterations iterations of Nesterov's
  // accelerated projected gradient on the whole contact network (Mazhar et al. 2015, with adaptive
  // restart), stopping early when its residual is below the tolerance, then NLGS sweeps again; this
  // repeats every network_delay sweeps until a plain NLGS sweep meets the usual convergence test, so
  // the solve ends on the same criterion as without it. Each APGD pass over the contacts counts as a
  // sweep (StepReport::n_iterations, the max_iterations budget). Changes the iterates: in checkpoints.
  // false (default): NLGS only. Ignored with Anderson mixing. Not the default because it does not
  // pay on piles: on the 1e4-sphere settling benchmark the same sweep-equivalents and CPU over the
  // first 0.1 s (22802 against 22690), 1.6 times the work on the resting pile (2779 against 1710
  // over 0.05 s), 1.4 times over the whole second (78967 against 56519), though it solves a deep frictionless chain in 4 times fewer passes than NLGS
  // (test_network_solver.cpp); docs/performance.md.
  bool network_solver = false;
  int network_delay = 10;
  int network_iterations = 200;
  // Whole-network correction (network_correction.hpp; case key contact.solver = "gauss-seidel-cg"): a
  // solve still unconverged after correction_delay sweeps, and every correction_period sweeps after
  // that, solves the NLGS iterate's frozen active set (closed contacts' normal equalities, sticking
  // ones' tangential too) for the impulse change by up to correction_iterations preconditioned CG
  // iterations on the Delassus operator, projects it on the cones and sweeps on; the solve ends on the
  // same convergence test. Changes the iterates: the switch is in checkpoints (with network_solver's
  // byte), and so are the delay, period and iterations (checkpoint version 10, written only with the
  // correction on: a checkpoint without it is version 9, unchanged). Ignored with
  // Anderson mixing and with the network solver. Not the default because it does not pay: on the
  // settling benchmark's compaction (first 0.1 s) it cuts the sweeps by 20-25 % but the updates by
  // 8-11 %, and its CG iterations cost about a sweep each: 1.04-1.8 times the CPU of the plain sweeps
  // (docs/performance.md, "Grain solver, session 14").
  bool network_correction = false;
  int correction_delay = 10;
  int correction_period = 10;
  int correction_iterations = 30;
  // Extrapolated warm start (setup_contacts; case key contact.warm_start_extrapolation): a contact
  // present in the last two accepted sub-steps starts from the reaction F* = F_n + c r (F_n - F_{n-1})
  // (world frame, P/h) instead of F_n, with r = (h_n + h) / (h_{n-1} + h_n) the ratio of the distances
  // between the sub-steps' midpoints, projected on the cone; other contacts start from F_n as before.
  // c = this factor, in [0, 1]; 0 (default): the last reaction, bit for bit as without it. Changes the
  // iterates: in checkpoints with the older reactions (version 11, written only with c > 0).
  double warm_start_extrapolation = 0.0;
  int max_iterations = 10000;        // NLGS sweeps per sub-step before declaring non-convergence
  int min_substeps = 1;              // n_min in n = max(n_min, ceil(8 v_max dt / r_min))
  double substep_factor = 8.0;       // the 8 in that rule
  int max_halvings = 6;              // sub-step halvings on non-convergence before giving up
  double alert_relative = 0.5;       // alert distance = alert_relative * r_min, unless:
  double alert_absolute = 0.0;       // if > 0, alert distance [m]
};

// A periodic box (docs/grains.md, "Periodic boxes"): along each axis k with axis[k], space repeats
// with the period L_k = hi[k] - lo[k]. The bodies' reference points (centres of mass) are wrapped into
// [lo, hi) at the end of every step; contacts between particles are found with the minimum image
// (the shortest of d + n L, which is unique within the contact reach as long as L_k exceeds
// 2 (2 e_max + alert + skin), e_max the largest body extent: checked at each build of the detection's
// list); walls repeat with the box too: a particle at its position wrapped into the box meets the
// walls within reach of a face also through their images across it (contact_setup.cpp; points that
// coincide across a face are one point, so a floor from lo to hi serves a grain at either face once).
// Not in checkpoints: set from the case.
template <int dim>
struct PeriodicBox {
  using Vec = typename Dim<dim>::Vec;
  std::array<bool, dim> axis{};            // periodic along axis k
  Vec lo = Vec::Zero(), hi = Vec::Zero();  // the span along the periodic axes [m]

  bool any() const {
    for (bool a : axis)
      if (a) return true;
    return false;
  }
  // x moved by a multiple of the periods into [lo, hi) along the periodic axes
  Vec wrapped(Vec x) const {
    for (int k = 0; k < dim; ++k) {
      if (!axis[k]) continue;
      const double period = hi[k] - lo[k];
      while (x[k] >= hi[k]) x[k] -= period;
      while (x[k] < lo[k]) x[k] += period;
      if (x[k] >= hi[k]) x[k] = lo[k];  // lo - (a rounding error) + L rounds to hi
    }
    return x;
  }
  // The first periodic axis along which a wall motion (translation v, angular velocity w) moves the
  // wall's points, or -1: supported are translations across the periodic axes and, in 3D, rotations
  // about the periodic axis (check_wall_motions refuses the rotations only: translations slide walls).
  int moved_axis(const Vec& v, const typename Dim<dim>::Spin& w) const {
    for (int k = 0; k < dim; ++k) {
      if (!axis[k]) continue;
      bool moves = v[k] != 0.0;
      if constexpr (dim == 2) {
        moves = moves || w[0] != 0.0;
      } else {
        for (int i = 0; i < 3; ++i) moves = moves || (i != k && w[i] != 0.0);
      }
      if (moves) return k;
    }
    return -1;
  }
  // [lo_box, hi_box] grown to the span along the periodic axes (where a particle may meet walls)
  void cover(Vec& lo_box, Vec& hi_box) const {
    for (int k = 0; k < dim; ++k)
      if (axis[k]) lo_box[k] = std::min(lo_box[k], lo[k]), hi_box[k] = std::max(hi_box[k], hi[k]);
  }
  // d moved by a multiple of the periods to |d_k| <= L_k / 2 (the minimum image)
  Vec nearest(Vec d) const {
    for (int k = 0; k < dim; ++k) {
      if (!axis[k]) continue;
      const double period = hi[k] - lo[k], half = 0.5 * period;
      while (d[k] > half) d[k] -= period;
      while (d[k] < -half) d[k] += period;
    }
    return d;
  }

  // Lees-Edwards boundaries (docs/grains.md, "Lees-Edwards boundaries"; Lees & Edwards 1972, J. Phys.
  // C 5): with lees_edwards, the images across the faces of the gradient axis y (axis 1) are shifted
  // along the flow axis x (axis 0) by n s(t) and move at n gamma_dot L_y e_x, n the number of periods
  // crossed upwards, s(t) = gamma_dot L_y t (mod L_x): the box follows the affine field
  // u = gamma_dot (y - y_mid) e_x. Needs x and y periodic, and z in 3D (set_periodic checks).
  bool lees_edwards = false;
  double shear_rate = 0.0;  // gamma_dot [1/s]
  // s(t) in [0, L_x): a function of the time only, so a restart gets the uninterrupted run's shift
  double shift(double t) const {
    const double period = hi[0] - lo[0];
    double s = std::fmod(shear_rate * (hi[1] - lo[1]) * t, period);
    if (s < 0.0) s += period;
    return s;
  }
  // The velocity of the image above relative to the body, gamma_dot L_y [m/s] (along x)
  double jump_speed() const { return shear_rate * (hi[1] - lo[1]); }
  // d = x_i - x_j moved to the nearest image of j (shift s): n y-periods off (the image
  // x_j + n (L_y e_y + s e_x)), then the minimum image along the other axes; n to `image`.
  Vec sheared_nearest(Vec d, double s, int& image) const {
    const double ly = hi[1] - lo[1], half = 0.5 * ly;
    image = 0;
    while (d[1] > half) d[1] -= ly, d[0] -= s, ++image;
    while (d[1] < -half) d[1] += ly, d[0] += s, --image;
    return nearest(d);
  }
  // x moved into the box through the sheared images: y into [lo, hi) (x by -n s, n the periods
  // removed), then x and z as wrapped(); n to `image`
  Vec sheared_wrapped(Vec x, double s, int& image) const {
    const double ly = hi[1] - lo[1];
    image = 0;
    while (x[1] >= hi[1]) x[1] -= ly, x[0] -= s, ++image;
    while (x[1] < lo[1]) x[1] += ly, x[0] += s, --image;
    if (x[1] >= hi[1]) x[1] = lo[1], x[0] -= s, ++image;  // lo - (a rounding error) + L_y rounds to hi
    return wrapped(x);
  }
};

struct StepReport {
  int n_substeps = 0;          // sub-steps actually taken (after halvings)
  long n_iterations = 0;       // NLGS sweeps, all sub-steps together
  long n_contact_updates = 0;  // contact updates done (contact-iterations: sweeps x contacts, less skipped open contacts and contacts with W_nn <= 0)
  int n_contacts = 0;          // contacts (within alert distance) at the last sub-step
  int n_active_contacts = 0;   // with p_n > 0 at the last sub-step
  double max_interpenetration = 0.0;  // largest final NLGS residual over the accepted sub-steps (see strict_residual) [m]
  double max_overlap = 0.0;    // largest geometric overlap max(0, -g) seen at detection [m]
  bool converged = true;       // false if a sub-step did not converge even after max_halvings
  int n_halvings = 0;          // sub-step halvings done
  int n_rest_accepted = 0;     // sub-steps at rest accepted on the ordinary test, the resting one not met
  long n_network_iterations = 0;  // passes of the whole-network accelerator (included in n_iterations)
  long n_partial_sweeps = 0;      // worklist sweeps that skipped settled contacts (included in n_iterations)
  long n_paired_updates = 0;      // pairs of contact updates done at once (3D; each pair counts 2 in n_contact_updates)
  long n_marked_sweeps = 0;       // partial sweeps that tested only the marked contacts (included in n_partial_sweeps)
  long n_open_noop_updates = 0;   // updates of open contacts that stay open, done without their arithmetic (in n_contact_updates)
  long n_orders_kept = 0;         // solves whose pairs' order was kept from the last one (3D; solve_contacts)
  long n_orders_patched = 0;      // ... patched from it where a few contacts came or went
  long n_corrections = 0;            // whole-network corrections (SolverParameters::network_correction)
  long n_correction_iterations = 0;  // their CG iterations (each about two passes over the contacts; not in n_iterations)
  long n_anderson_mixes = 0;  // sweep outputs replaced by an Anderson combination (SolverParameters::anderson_depth)
};

// A fixed set's motion refused (set_fixed_motion, check_fixed_motions at set_periodic, the rotating sets'
// measures): the set's group, and whether the refusal is about its free rotation (its inertia, torque,
// axis or pivot, its grains' mass or its reach as it turns) rather than the rest of its motion (free axes,
// mass, load, velocity, position). A case names grains[i].free_rotation or grains[i].free by it
// (sim/build.cpp), not by the message's words.
class FixedSetError : public Error {
 public:
  FixedSetError(int group, bool rotation, std::string what, std::string where, std::string hint)
      : Error(std::move(what), std::move(where), std::move(hint)), group_(group), rotation_(rotation) {}
  int group() const { return group_; }
  bool rotation() const { return rotation_; }

 private:
  int group_;
  bool rotation_;
};

// A grain refused by an initial check (validate's: two grains overlapping, the lower index named; a grain outside
// the domain; a free grain in a wall, validate_wall_overlaps; a free set's grain in a wall or another fixed set's,
// validate_free_sets; set_periodic's across the faces, periodic_overlaps' first pair i < j: grain i, a free grain
// in a wall's image, validate_wall_images, a free set's, validate_free_set_images, a body outside the span by its
// first grain, and so a fixed body outside a Lees-Edwards y span, check_lees_edwards): its particle index, by which
// a case names the grain's [[grains]] entry (sim/build.cpp), not by the message's words. A refusal of two grains
// carries the other's index too, other() (else -1), and its words for a where naming both, pair_message().
class GrainError : public Error {
 public:
  GrainError(int particle, std::string what, std::string where, std::string hint, int other = -1,
             std::string pair_message = {})
      : Error(std::move(what), std::move(where), std::move(hint)),
        particle_(particle),
        other_(other),
        pair_message_(std::move(pair_message)) {}
  int particle() const { return particle_; }
  int other() const { return other_; }
  const std::string& pair_message() const { return pair_message_; }

 private:
  int particle_, other_;
  std::string pair_message_;
};

template <int dim>
class GrainSystem {
 public:
  using D = Dim<dim>;
  using Vec = typename D::Vec;
  using Spin = typename D::Spin;
  using Orientation = typename D::Orientation;

  // Materials: friction table, symmetric, n_materials x n_materials, default 0 (frictionless).
  explicit GrainSystem(int n_materials = 1);
  void set_n_materials(int n);  // keeps the existing pairs
  int n_materials() const { return n_materials_; }
  void set_friction(int m1, int m2, double mu);
  double friction(int m1, int m2) const { return friction_[m1 * n_materials_ + m2]; }
  // Rolling resistance (docs/grains.md, "Rolling resistance"): the dimensionless mu_r of a pair,
  // symmetric, default 0 (none). A contact's rolling torque impulse M obeys |M| <= mu_r a p_n, with a
  // the reduced radius r_i r_j / (r_i + r_j) (the grain's radius at a wall). Solved by the NLGS, with
  // Anderson mixing and with the network solver alike (their unknowns include M).
  void set_rolling_friction(int m1, int m2, double mu_r);
  double rolling_friction(int m1, int m2) const { return rolling_friction_[m1 * n_materials_ + m2]; }

  // Adding grains (returns the body index).
  int add_grain(const Vec& x, double radius, double density, int material, const Vec& v = Vec::Zero());
  // A rigid cluster of particles given by world centres and radii; its orientation starts as the
  // rotation from its principal axes to the world (3D), 0 (2D).
  int add_cluster(const std::vector<Vec>& centres, const std::vector<double>& radii, double density,
                  int material, const Vec& v = Vec::Zero());
  // Fixed (kinematic) bodies (docs/grains.md, "Fixed and kinematic grains"): a fixed body moves with
  // the velocity and angular velocity it has (about its centre of mass), whatever gravity, forces and
  // contacts; two fixed bodies never make a contact. set_fixed(b, true) puts it in group 0; a group
  // in [0, 254] names which sum of fixed_force it reports to.
  void set_fixed(int body, bool fixed);
  void set_fixed_group(int body, int group);
  int n_fixed_groups() const;  // 1 + the largest group of a fixed body; 0 when none is fixed

  // The motion of a fixed group (docs/grains.md, "Fixed sets: motion times, free directions"), set
  // with set_fixed_motion once the group has a body (bodies that join it later, by set_fixed_group, are
  // part of it from the next step on); without one a fixed body keeps the v and
  // omega it has (as before). Not state: set from the case (a checkpoint holds the bodies' velocities
  // and positions, the set's free velocity among them, and a freely rotating set's accumulated angle;
  // load() keeps the motions set, and setting a motion again keeps the angle).
  //  - velocity, angular_velocity: imposed on every body of the group (about its own centre), from
  //    motion_start to motion_end, at rest outside (exact within the sub-steps that hold them: a
  //    sub-step moves with the velocity times the part of it inside the window);
  //  - free: the axes along which the velocity is not imposed. Then the group moves as ONE rigid body
  //    of mass `mass` (0: the sum of its bodies' masses) along them, under gravity (m g), the constant
  //    external force `load` [N; 2D: N/m] and its contacts, solved implicitly in the contact solve
  //    (its bodies share the free velocity; no rotation: angular_velocity must be 0), its imposed
  //    components as above. Solve options that work on the whole network (Anderson mixing, the
  //    network solver and correction) and rolling resistance at its contacts are refused (step).
  // A freely rotating set's axis (FixedMotion::rotation_axis): a direction in 3D (2D: z, whatever it
  // says), given as a coordinate axis 0, 1, 2 = x, y, z (as before: the unit vector) or as a vector
  // (normalised by set_fixed_motion; 0, non-finite and, from an index, one outside [0, 2] refused there).
  struct RotationAxis {
    Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
    RotationAxis() = default;
    RotationAxis(int k)  // NOLINT(google-explicit-constructor): m.rotation_axis = 1 reads as before
        : direction(k >= 0 && k < 3 ? Eigen::Vector3d(Eigen::Vector3d::Unit(k))
                                    : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN())) {}
    RotationAxis(const Eigen::Vector3d& n) : direction(n) {}  // NOLINT(google-explicit-constructor)
  };
  struct FixedMotion {
    Vec velocity = Vec::Zero();
    Spin angular_velocity = Spin::Zero();
    double start = -std::numeric_limits<double>::infinity();  // [s]
    double end = std::numeric_limits<double>::infinity();     // [s]
    std::array<bool, dim> free{};
    Vec load = Vec::Zero();  // [N] (2D: N/m)
    double mass = 0.0;       // [kg] (2D: kg/m); 0: the sum of the bodies' masses
    // Free rotation (fixed_sets.cpp): the set turns as one rigid body about one axis (2D: z; 3D:
    // rotation_axis, any direction: a coordinate axis 0, 1, 2 = x, y, z, or a vector, which
    // set_fixed_motion normalises) through its centre of mass (the mass-weighted mean of its
    // bodies' centres) or through `pivot` (a hinge: it does not move, no free axis, velocity 0),
    // under the constant torque `torque` about that axis [N m; 2D: N m/m], its contacts, and about a
    // pivot the moment of its weight (mass x gravity) and load at its centre of mass, with the moment
    // of inertia `inertia` [kg m^2; 2D: kg m^2/m] (0: its bodies', sum of I_i + m_i |r_i,perp|^2);
    // Its initial angular velocity is its bodies' (bodies.omega, which a case's angular_velocity sets;
    // the motion is set again after a checkpoint is loaded): angular_velocity must be 0.
    bool free_rotation = false;
    RotationAxis rotation_axis{};
    bool has_pivot = false;
    Vec pivot = Vec::Zero();  // [m]
    double torque = 0.0;
    double inertia = 0.0;
    bool any_free() const { return std::find(free.begin(), free.end(), true) != free.end(); }
    bool driven() const { return any_free() || free_rotation; }
  };
  // Throws grainflow::Error for a group with no body, a mass < 0, a free group with an angular
  // velocity, or a free axis that is periodic (set_periodic, either order).
  void set_fixed_motion(int group, const FixedMotion& motion);
  const FixedMotion* fixed_motion(int group) const {
    return group >= 0 && std::size_t(group) < fixed_motion_.size() && fixed_motion_set_[std::size_t(group)]
               ? &fixed_motion_[std::size_t(group)]
               : nullptr;
  }
  // A free group's mean centre of its bodies [m] and its (shared) velocity [m/s]; a freely rotating
  // group's: its centre of mass and that point's velocity (the velocity 0 about a pivot).
  Vec fixed_set_position(int group) const;
  Vec fixed_set_velocity(int group) const;
  // A freely rotating group's angular velocity about its axis [rad/s] and angle [rad], 0 for others. The
  // angle is the one the set has turned about its axis since the start (0 before its first step, 2D and
  // 3D, single grains and clusters alike), accumulated, unbounded: the sum over its accepted sub-steps
  // of the angle h w.n its pose is turned by (move_rotating_sets), state of the system (a checkpoint
  // holds it). After loading a checkpoint of version 11 or older (which has none) it continues from
  // what those reported: its first body's orientation about the axis (2D its accumulated angle q; 3D
  // 2 atan2(q.n, q_w), mod 4 pi, a cluster's offset by its principal frame's angle).
  double fixed_set_angular_velocity(int group) const;
  // A freely rotating group's unit axis (3D: its motion's rotation_axis, normalised; 2D: 1), 0 for others.
  Spin fixed_set_axis(int group) const;
  double fixed_set_angle(int group) const;
  // A freely rotating group's centre of rotation (its pivot, or its centre of mass) and its moment of
  // inertia about its axis through it (the motion's `inertia`, or its bodies'), from the bodies' present
  // state; throws for a group that does not rotate freely (the fluid coupling's rotating sets).
  Vec fixed_set_rotation_centre(int group) const;
  double fixed_set_inertia(int group) const;
  // A free set's offset d = x - c of one of its points x from a point c of it (its centre), moved to its
  // nearest image along the axes its own lever arms and centre take through the images (docs/grains.md,
  // "Free sets in periodic boxes"; in a Lees-Edwards box through the sheared images at this time): the
  // lever arm the grain side uses, for the fluid coupling's torques and stiffness. d itself outside a
  // periodic box, for a group that is not a free set, and where d is its own nearest image.
  Vec fixed_set_offset(int group, const Vec& d) const;

  std::size_t n_bodies() const { return bodies.size(); }
  std::size_t n_particles() const { return particles.size(); }

  // Output accessors.
  Vec particle_position(int p) const {
    const int b = particles.body[p];
    return bodies.x[b] + D::rotate(bodies.q[b], particles.offset[p]);
  }
  Vec particle_velocity(int p) const {
    const int b = particles.body[p];
    return bodies.v[b] + D::spin_cross(bodies.omega[b], D::rotate(bodies.q[b], particles.offset[p]));
  }
  int particle_contacts(int p) const { return particles.n_contacts[p]; }
  double kinetic_energy() const;  // translational + rotational of the free bodies [J] (2D: per metre of depth)
  // The mean stress of a Lees-Edwards box (docs/grains.md, "Lees-Edwards boundaries"), compression
  // positive [Pa]: contact part sigma_ij = (1/(V dt)) sum over the last step's sub-steps and particle
  // contacts of P_i l_j, P the impulse on particle a, l = x_a - x_b the branch to b's image the
  // contact sees (n (r_a + r_b + g)), V the box's volume (2D: area): the step's time average. Exact
  // for single disks or spheres (for clusters the branch is between the touching particles, the
  // members' internal forces left out). Zero before the first step and outside a Lees-Edwards box.
  // Kinetic part (1/V) sum_b m v'_i v'_j at the end of the step over the free bodies (a fixed body's
  // velocity is imposed: left out), v' the velocity less the affine field gamma_dot (y - y_mid) e_x
  // (zero when not every axis is periodic).
  const Eigen::Matrix<double, dim, dim>& contact_stress() const { return contact_stress_; }
  Eigen::Matrix<double, dim, dim> kinetic_stress() const;
  double mass(int body) const { return bodies.inverse_mass[body] > 0 ? 1.0 / bodies.inverse_mass[body] : 0.0; }
  double min_radius() const;
  double max_radius() const;

  // Advances the state by dt with sub-steps (see the file comment); throws DivergenceError on NaN.
  StepReport step(double dt);

  // The periodic box (PeriodicBox above). Throws grainflow::Error for a bad span (hi <= lo), a
  // boundary point outside the span along a periodic axis, a wall element lying on a periodic face,
  // or a body whose centre is outside [lo, hi) (naming the body and its position: a grain placed
  // outside is more likely a mistake of the span than a wish to wrap). Set it after the grains and
  // boundaries are added; an empty box (no axis) turns periodicity off. Also refused: grains that overlap
  // through the faces (periodic_overlaps), a free grain (a body in no fixed set) that overlaps a wall's
  // periodic image (validate_wall_images: a GrainError naming the grain, the wall's tag and element, the
  // overlap and the faces), and a free set (free axes or free rotation) whose grain overlaps, through the
  // faces, what it touches (touch_rule): another fixed set's body or a wall's image
  // (validate_free_set_images; group_names[g] names fixed group g, as in validate).
  // initial_overlaps: false skips the three overlap checks (a checkpoint's load: its overlaps are the run's
  // contacts, up to what its contact tolerance lets through, which may exceed 1e-3 r; validate's direct
  // check is the build's only too).
  void set_periodic(const PeriodicBox<dim>& box, const std::vector<std::string>& group_names = {},
                    bool initial_overlaps = true);
  const PeriodicBox<dim>& periodic() const { return periodic_; }
  // set_periodic's initial-overlap check across the faces: the pairs i < j of particles of different
  // bodies, not both fixed, both within 2 r_max + b of a periodic face at their positions wrapped into
  // `box` (a Lees-Edwards box: through the images shifted by s(time); b how far the particles' positions lie
  // beyond the span, a cluster's member's, 0 for single grains), whose minimum image is not their difference
  // at their positions (validate's test) and overlaps by more than `tolerance` times the smaller radius; in
  // order of (i, j), only the first if first_only. Found in a grid of cells 2 r_max wide over those
  // particles, each looked up at its images across the faces (and, where b > 0, at its wrapped position:
  // a member beyond a face meets the grains at the other there); N log N, a sort (before session 21 every
  // pair of them, N^2; before session 24 the band was 2 r_max, and a member beyond the span was missed).
  struct PeriodicOverlap {
    int i, j;
    double overlap;  // [m]
  };
  // free_sets: instead the pairs of bodies of two different fixed sets, one of them free (touch_rule; the
  // pairs the plain check leaves out), found the same way among the fixed sets' particles.
  std::vector<PeriodicOverlap> periodic_overlaps(const PeriodicBox<dim>& box, double tolerance, bool first_only,
                                                 bool free_sets = false) const;
  // Throws grainflow::Error (naming the axis) when a period of the box is not longer than
  // 2 (2 e + alert + skin), e the largest body extent, with the alert distance and the Verlet skin of
  // `parameters`: the check the first list build makes, for `grainflow check`.
  void check_period_lengths() const;

  // Throws grainflow::Error naming the first bad grain: radius or mass <= 0, NaN/inf in any state
  // array, two particles of different bodies (not both fixed: those make no contact) overlapping by
  // more than overlap_tolerance * min(r_i, r_j), a particle outside [domain_lo, domain_hi] (when domain_lo < domain_hi);
  // a particle of a free set (free axes or free rotation: set_fixed_motion) overlapping what the set
  // touches (touch_rule), a wall or a body of another fixed set, by more than overlap_tolerance times its
  // radius (the smaller one's), which its first step would push out (validate_free_sets; group_names[g]
  // names fixed group g in the message, as the case's tags).
  void validate(double overlap_tolerance = 1e-3, const Vec& domain_lo = Vec::Zero(),
                const Vec& domain_hi = Vec::Zero(), const std::vector<std::string>& group_names = {}) const;

  // Complete state for exact restart (binary, versioned). load() replaces everything.
  void save(std::ostream& out) const { write_state(out, false); }
  void load(std::istream& in) { read_state(in, false); }
  // In-memory copy of the whole state for a scheme that steps and steps back (the coupled
  // predictor-corrector): restore() brings it back bit for bit, a boundary motion whose start is still
  // to come within the step included (which a checkpoint refuses). Not a checkpoint: this build only.
  std::string snapshot() const;
  void restore(const std::string& snapshot);

  // Last sub-step's contacts (impulses in the local frame; force = impulse / h).
  // The solver data (mu, W, target gaps) are copied from the sweep records on the first call after
  // a sub-step (contact_setup.cpp, copy_solver_data): not safe to call from two threads at once.
  const ContactSet<dim>& contacts() const;
  double last_substep() const { return last_h_; }
  // Builds of the detection's Verlet list since construction (a statistic of the cache, not state).
  long n_neighbour_builds() const { return n_neighbour_builds_; }
  // The list itself (neighbours.cpp), for tests: particle i's listed partners are the low key bits
  // neighbour_keys()[neighbour_starts()[i] .. neighbour_starts()[i + 1]) (not state either).
  const std::vector<int>& neighbour_starts() const { return neighbour_start_; }
  const std::vector<std::uint32_t>& neighbour_keys() const { return neighbour_key_; }

  // State ----------------------------------------------------------------------------------------
  Bodies<dim> bodies;
  Particles<dim> particles;
  Boundaries<dim> boundaries;
  Vec gravity = Vec::Zero();  // [m/s^2]
  // Per fixed group (set_fixed_group), the mean force [N] and torque [N m] that the contacts with free
  // bodies exerted on its bodies over the last step (as Boundaries::tag_force); the torque is the sum
  // of each body's about its own centre of mass, except for a freely rotating set: about the set's
  // centre of mass or pivot. Empty when no body is fixed; not state (not saved).
  std::vector<Vec> fixed_force;
  std::vector<Spin> fixed_torque;
  // Per body, theta a >= 0 of a drag that the fluid coupling treats implicitly (a = beta dt / m,
  // coupling/coupled_stepper.hpp): the contacts then move the body with the inverse mass
  // 1 / (m (1 + theta a)), so that a body held by contacts carries its full weight (the drag reacts to
  // the velocity change the contacts make as it does to the held force's). Set by the coupling before
  // every step, not part of the state (not saved); empty or 0: plain inverse mass. A single grain's
  // rotation is not scaled (an unresolved grain's drag acts at its centre; for a resolved grain, whose
  // held fluid torque is divided by 1 + theta (a + a_rot), contacts holding it by friction carry only
  // part of that torque: not done); a free cluster's is its generalised mass's (implicit_cluster below). A driven set
  // (set_fixed_motion with free axes) moves with 1 / (M (1 + k)), k its first body's factor, and under its load plus
  // the sum of its bodies' bodies.force.
  std::vector<double> implicit_drag_factor;
  // Per body, theta b >= 0 of the rotational drag that the fluid coupling treats implicitly on a freely
  // rotating fixed set (b = dt sum_i beta_i |r_i,perp|^2 / I, coupling/grain_forces.cpp,
  // hold_driven_sets): the set turns with the inverse inertia 1 / (I (1 + theta b)), its first body's
  // factor, for its torques and its contacts alike. Set by the coupling before every step, not state;
  // empty or 0: the plain inverse inertia (a dry run).
  std::vector<double> implicit_rotation_factor;
  // Per body, the cross term C = theta dt P sum_i beta_i (n x r_i) (kg m; P the free axes' projector) of
  // the implicit drag on a fixed set that both translates (free axes) and rotates freely in a fluid
  // (hold_driven_sets): the set's generalised mass over (v_c, w) is then A = [[M (1 + theta a) P, C],
  // [C^T, I (1 + theta b)]], solved exactly (fixed_sets.cpp, begin_fixed_motions and the contacts at the
  // point where A is block diagonal). Set by the coupling before every step, not state; empty: none.
  std::vector<Vec> implicit_drag_cross;
  // A free cluster (a body of several grains) in a fluid with implicit drag (coupling/grain_forces.cpp, hold_forces;
  // docs/coupling.md, "A free cluster's rotation"): the drag's backward Euler on its rigid motion V = (v, w) is the
  // generalised mass A = [[m' 1, -[C]x], [[C]x, I' ]] (3D; 2D: [[m' 1, C_perp], [C_perp^T, I']]), m' = m (1 + theta
  // a) (1 / effective inverse mass, implicit_drag_factor), C = theta dt sum_q beta_q r_q (implicit_cluster_cross,
  // kg m; r_q the grains' arms from its centre of mass at the step's start), I' = I + theta dt B
  // (implicit_cluster_rotation, kg m^2: B = sum_q beta_q [r_q]x^T [r_q]x in the world frame plus the resolved
  // grains' rotational stiffness; 2D: sum_q beta_q |r_q|^2). About the point x + d, d = C / m', A is block diagonal,
  // diag(m' 1, J'), J' = I' - m' [d]x^T [d]x (2D: I' - m' |d|^2), positive definite: each sub-step moves the cluster
  // as a rigid body of mass m' and inertia J' about x + d (its free velocity, its contacts' lever arms and inverse
  // masses), which is the exact solve of A dV = h (G + F) + sum J^T R (step.cpp, compute_free_velocity and
  // substep). Per body; implicit_cluster flags the bodies that take it (free bodies of >= 2 grains with a > 0); all
  // three empty, or a body not flagged: the plain rigid body (single grains always). Set by the coupling before
  // every step, not state (not saved).
  using SpinMatrix = Eigen::Matrix<double, D::n_spin, D::n_spin>;
  std::vector<unsigned char> implicit_cluster;
  std::vector<Vec> implicit_cluster_cross;
  std::vector<SpinMatrix> implicit_cluster_rotation;
  SolverParameters parameters;
  // Two independent contact updates at once in the 3D sweep (solve_contacts, update_pair): exact (the
  // same iterates bit for bit), so not a solver parameter and not saved; false only to test that.
  bool paired_updates = true;
  // Partial worklist sweeps that test only the contacts an update may have woken (solve_contacts,
  // "marked partial sweeps"): exact too, false only to test that (every header scanned).
  bool marked_sweeps = true;
  // Updates of open contacts that stay open done without the update's arithmetic where it provably
  // changes nothing but the impulse's zero signs (solve_contacts, "open no-op updates"): exact, false
  // only to test that.
  bool open_noop_updates = true;
  // For tests: the pairs' order kept for the last solve (solve_contacts), if any, is a permutation of
  // its contacts in which each body's contacts come in their numbering's order (what makes the ordered
  // sweep the one-at-a-time sweep bit for bit). True when no order is kept.
  bool sweep_order_is_valid() const;
  double time = 0.0;  // [s]

 private:
  struct SavedState {  // what a sub-step changes before it is accepted (save_state, step.cpp)
    std::vector<Vec> v;
    std::vector<Spin> omega;
    Boundaries<dim> boundaries;
  };
  using WorldInertia = std::conditional_t<dim == 2, Eigen::Matrix<double, 1, 1>, Eigen::Matrix3d>;

  // Stages of a sub-step, in order.
  // Returns whether the NLGS converged; its final residual goes to `residual` (the caller adds it to
  // the report only for an accepted attempt).
  bool substep(double h, StepReport& report, double& residual);
  void compute_free_velocity(double h);
  void detect_contacts(double alert);
  void setup_contacts(double h, double tolerance);
  int solve_contacts(double h, double tolerance, StepReport& report, double& residual);
  void integrate_positions(double h);
  void store_warm_start(double h, bool accepted = true);
  void accumulate_boundary_impulses(double h);
  // After a step (periodic box): every body's centre into [lo, hi) along the periodic axes (a
  // Lees-Edwards box: through the sheared images, its velocity with them).
  void wrap_positions();
  // Throws grainflow::Error for what a Lees-Edwards box does not support (set_periodic, step): x or y
  // (or, in 3D, z) not periodic, walls, a fixed body moving along y or with its centre outside the y
  // span (fixed bodies are met through the sheared images; they are not wrapped across y), the
  // whole-network solvers.
  void check_lees_edwards(const PeriodicBox<dim>& box) const;
  // Throws grainflow::Error naming the boundary when a wall's prescribed motion rotates its points out
  // of their periodic coordinates (set_periodic; step, for a motion set after the box); a translation
  // along a periodic axis (a sliding wall) is supported.
  void check_wall_motions(const PeriodicBox<dim>& box) const;
  // Periodic box: whether a wall point lies outside the span [lo - 1e-12 L, hi + 1e-12 L] along a
  // periodic axis (a wall that has slid): the detection then finds each element's images from its box.
  bool walls_leave_span() const;
  // Throws grainflow::Error when a period is too short for the minimum image (build_neighbours).
  void check_periods(double alert, double skin) const;
  // Adds the sub-step's contact impulses on fixed bodies to fixed_impulse_ (step).
  void accumulate_fixed_impulses();
  std::vector<Vec> fixed_impulse_;
  std::vector<Spin> fixed_angular_impulse_;
  // Fixed motions (set_fixed_motion; fixed_sets.cpp): per group, and for the free ("driven") groups
  // their bodies (the first is the one the sweeps move: the other bodies' contacts are its own in the
  // sweep records), and per body the mask of the axes the sweeps may change (ones but for a driven
  // group's first body; empty when no group is driven).
  std::vector<FixedMotion> fixed_motion_;
  std::vector<unsigned char> fixed_motion_set_;
  // Per group, a freely rotating set's accumulated angle about its axis (fixed_set_angle; in the
  // checkpoint from version 12): NaN or past the end, none stored: 0, or, after loading an older
  // checkpoint (fixed_angle_from_orientation_), its first body's orientation angle (orientation_angle).
  std::vector<double> fixed_angle_;
  bool fixed_angle_from_orientation_ = false;
  double stored_fixed_angle(int group) const;
  double orientation_angle(int group) const;
  bool any_free_rotation() const;  // some set rotates freely: the checkpoint holds the angles (version 12)
  // a rotating set's centre of rotation, centre of mass, inverse inertia about its axis and extent
  // about its centre (measure_rotating_set)
  struct RotationMeasure {
    Vec centre = Vec::Zero(), mass_centre = Vec::Zero();
    double inverse_inertia = 0.0, lever = 0.0;
  };
  struct DrivenSet {
    int group;
    std::vector<int> members;
    double inverse_mass;
    Vec free_mask;
    // free rotation: the axis, and per sub-step (begin_fixed_motions) the centre of rotation (pivot or
    // centre of mass), the inverse moment of inertia about it (in the sub-step, with the fluid's
    // implicit rotational drag: driven_inverse_inertia), the set's extent about it, its centre's
    // velocity (after the solve: finish_driven_sets) and its new bodies' centres (integrate_positions)
    bool rotates = false;
    Spin axis = Spin::Zero();
    Vec centre = Vec::Zero(), mass_centre = Vec::Zero(), centre_velocity = Vec::Zero();
    double inverse_inertia = 0.0, lever = 0.0;
    // translating and rotating in a fluid (implicit_drag_cross): t = C / (M (1 + theta a)), the shift of
    // the contacts' centre from `centre` (n x shift = t) and the velocity there, v_c + w t; 0 otherwise
    Vec tilt = Vec::Zero(), shift = Vec::Zero();
    std::vector<Vec> moved;
    void take(const RotationMeasure& n);
  };
  std::vector<DrivenSet> driven_sets_;
  std::vector<int> driven_of_body_;  // index in driven_sets_, -1
  // Driven sets in a periodic box (fixed_sets.cpp): the axes along which a set's offsets go through the
  // images, an offset through them (Lees-Edwards: through y first, the image count n to `image`), a
  // set's mass centre so found, and per body the image n of a driven set's member, its stored centre
  // being n y-periods above the rigid body's (0 elsewhere; begin_fixed_motions)
  std::array<bool, dim> set_image_axes(int group) const;
  Vec through_images(const std::array<bool, dim>& axes, Vec d, int& image) const;
  Vec set_mass_centre(int group, const std::vector<int>& members, const Vec* near) const;
  Vec set_centre_velocity(const std::vector<int>& members, const Vec& centre, const std::array<bool, dim>& axes) const;
  std::vector<int> member_image_;
  std::vector<Vec> driven_mask_;
  void update_driven_sets();            // driven_sets_ from fixed_motion_ and bodies.fixed
  void check_fixed_motions(const PeriodicBox<dim>& box) const;
  // Stages of a sub-step (substep): the imposed velocities and the driven sets' free velocity
  // v* = v + h (g + F/M) along their free axes; after setup_contacts, the driven sets' contacts in
  // the sweep records (their body, Delassus blocks with the set's inverse mass along its free axes,
  // the warm start on it); after the solve, the set's velocity to all its bodies.
  void begin_fixed_motions(double h);
  void setup_driven_contacts();
  void finish_driven_sets();
  Vec driven_load(const DrivenSet& d) const;            // its load + its bodies' bodies.force
  double driven_inverse_mass(const DrivenSet& d) const;  // 1 / (M (1 + k)), k: implicit_drag_factor
  double driven_torque(const DrivenSet& d) const;  // a rotating set's bodies' bodies.torque about its axis
  double driven_inverse_inertia(const DrivenSet& d) const;  // 1 / (I (1 + k)), k: implicit_rotation_factor
  // A rotating set's centre, mass centre, inverse inertia and extent from its bodies' present state
  // (fixed_sets.cpp); the poses of the rotating sets after a sub-step of h (integrate_positions: rigid
  // rotations of their bodies about the centre; false when no set rotates), then put in place.
  RotationMeasure measure_rotating_set(const DrivenSet& d) const;
  std::vector<int> group_members(int group) const;  // the bodies of fixed group `group`
  // Which bodies touch (neighbours.cpp; docs/grains.md, "Fixed and kinematic grains"): a free grain
  // touches every body and the walls; a body of a set with an imposed motion neither another fixed
  // body nor a wall (both sides would have W = 0); a body of a free (driven) set touches the walls and
  // the fixed bodies of the other sets (the set's compliance alone, or both sets' where both are
  // free), never its own set's. fa, fb: bodies.fixed (0: not fixed), da, db: of a driven set.
  static bool touch_rule(unsigned char fa, bool da, unsigned char fb, bool db) {
    return fa == 0 || fb == 0 || (fa != fb && (da || db));
  }
  std::vector<unsigned char> driven_bodies() const;  // per body, 1: a fixed body of a driven set
  // validate's check of the free sets' initial overlaps with walls and other sets (fixed_sets.cpp); xp: the
  // particles' positions
  void validate_free_sets(double overlap_tolerance, const std::vector<Vec>& xp,
                          const std::vector<std::string>& group_names) const;
  // set_periodic's check of the same through the periodic images (fixed_sets.cpp), in `box`
  void validate_free_set_images(const PeriodicBox<dim>& box, double overlap_tolerance,
                                const std::vector<std::string>& group_names) const;
  // set_periodic's check of the free grains' initial overlaps with the walls' periodic images
  // (grain_system.cpp; validate_wall_overlaps' through the faces), in `box`
  void validate_wall_images(const PeriodicBox<dim>& box, double overlap_tolerance) const;
  // a free set's grain p in an error: set "name" (fixed group g), body b (grain p)
  std::string set_where(std::size_t p, const std::vector<std::string>& group_names) const;
  // validate's check of the free grains' initial overlaps with the walls (grain_system.cpp); order: the
  // particles sorted by their positions' x
  void validate_wall_overlaps(double overlap_tolerance, const std::vector<Vec>& xp, const std::vector<int>& order) const;
  bool move_rotating_sets(double h);
  void place_rotating_sets(double h);

  void save_state(SavedState& s) const;
  void restore_state(const SavedState& s);
  // save/load (snapshot false) and snapshot/restore (true: Boundaries' starts still to come too).
  void write_state(std::ostream& out, bool snapshot) const;
  void read_state(std::istream& in, bool snapshot);
  void update_world_inertia();
  // Largest grain speed |v| + |w| extent [m/s], over every body or over the free ones only (the
  // at-rest switch: fixed bodies count there as walls do).
  double max_grain_speed(bool free_only = false) const;
  // The largest speed of a fixed body at the points of its contacts (grain_system.cpp).
  double fixed_contact_speed() const;
  // The largest speed a fixed set with a motion (set_fixed_motion) can reach within the step [t, t + dt]
  // (fixed_sets.cpp): a set whose window overlaps the step at its imposed speed, a driven set at its free
  // speed plus dt |F/M| along its free axes; 0 when no motion is set. For the sub-step rule (step): the
  // bodies' present speeds (max_grain_speed) miss a set that starts within the step and a driven set's
  // acceleration by its load.
  double fixed_motion_speed(double dt) const;
  // Largest speed of the boundary elements that can come within reach of a grain during a step dt
  // (see step.cpp): a fast wall far from every grain does not set the sub-step.
  double reachable_boundary_speed(double dt, double grain_speed) const;
  double alert_distance() const;

  PeriodicBox<dim> periodic_;
  std::vector<Vec> particle_w_;  // periodic box: particle centres wrapped into it (detect_contacts)
  // Lees-Edwards box: per contact, n gamma_dot L_y, the x velocity of body b's image the contact sees
  // relative to body b (setup_contacts; the sweeps subtract it from the relative velocity)
  std::vector<double> lees_jump_;
  Eigen::Matrix<double, dim, dim> stress_impulse_ = Eigen::Matrix<double, dim, dim>::Zero();  // sum P l^T (step)
  Eigen::Matrix<double, dim, dim> contact_stress_ = Eigen::Matrix<double, dim, dim>::Zero();
  void accumulate_stress();  // a sub-step's P l^T into stress_impulse_ (Lees-Edwards box; grain_system.cpp)

  int n_materials_ = 1;
  std::vector<double> friction_;
  std::vector<double> rolling_friction_;  // mu_r per pair, as friction_
  bool any_rolling_friction() const;

  // Warm-start cache: contact keys (sorted) and their reactions P/h (world frame) from the last
  // sub-step; world frame so that a rotated tangent basis does not scramble the friction.
  std::vector<std::uint64_t> cache_key_;
  std::vector<Vec> cache_force_;
  // Their rolling torque impulses M/h (world frame), when the last sub-step had rolling resistance at
  // some pair (rolling_active_); empty otherwise.
  std::vector<Spin> cache_moment_;
  // The sub-step before's cache (keys, reactions P/h) and the lengths of the two sub-steps that wrote
  // them, for the extrapolated warm start (SolverParameters::warm_start_extrapolation > 0 only; empty
  // otherwise). cache_h_: the length of the sub-step of cache_force_, older_h_: of older_force_.
  std::vector<std::uint64_t> older_key_;
  std::vector<Vec> older_force_;
  double cache_h_ = 0.0, older_h_ = 0.0;

  // Workspace (rebuilt every sub-step; kept to avoid reallocations).
  mutable ContactSet<dim> contacts_;
  mutable bool contacts_solver_data_stale_ = false;  // contacts_' mu, W, target gaps, frames, lever arms not yet copied from sweep_
  void copy_solver_data() const;                     // copies them (contact_setup.cpp)
  std::vector<WorldInertia> world_inverse_inertia_;  // 0 for fixed bodies
  std::vector<double> effective_inverse_mass_;       // 0 for fixed bodies
  std::vector<double> scalar_inverse_inertia_;       // s where the world inverse inertia is s I, else NaN
  // Free clusters with the implicit drag's rotation (implicit_cluster): per body the shift d = C / m' of the point
  // about which its generalised mass is block diagonal (update_world_inertia; 0 elsewhere), and whether any body
  // takes that path this sub-step. Its contacts' lever arms are taken from x + d and its velocity is that point's,
  // v + w x d, from compute_free_velocity to the end of the solve (shift_cluster_arms, unshift_clusters).
  std::vector<Vec> cluster_shift_;
  bool any_cluster_shift_ = false;
  bool takes_cluster_path(std::size_t b) const { return any_cluster_shift_ && implicit_cluster[b] != 0; }
  void shift_cluster_arms(double sign);  // the clusters' contacts' arms in sweep_ moved by sign d (step.cpp)
  void unshift_clusters();               // after the solve: arms back from x, v = v_d - w x d (step.cpp)
  std::vector<Vec> particle_x_;
  std::vector<Vec> free_v_;          // v* and w* of the sub-step, before any impulse (Anderson mixing)
  std::vector<Spin> free_omega_;
  // Anderson mixing workspace: the last anderson_depth + 1 sweep residuals and outputs (columns of
  // n_contacts * dim, one after another; single precision, see solve_contacts)
  std::vector<float> anderson_f_, anderson_g_;
  // Skipping open contacts (see solve_contacts): per body, the bound on its contact velocity changes
  // during the solve and its largest lever arm (per contact, the bound at which it is swept again:
  // SweepHead::bound, below)
  std::vector<double> drift_, lever_;
  // The sweep's view of the contacts (solve_contacts), written by setup_contacts: per contact, what
  // one update reads and writes, in one record (the contact arrays hold the same values, one array
  // per field, for the output, the network solver and the tests; their solver data are copied from the
  // records when read, copy_solver_data), so that an update touches four
  // or five cache lines (3D) instead of one or two in each of about fifteen arrays, and the contacts a
  // partial sweep skips cost only their header: the bodies and the bound at which the contact is
  // updated again (an open contact's wake bound; with worklist sweeps, its settle bound, and
  // sweep_open_ says whether it is open, its wake bound then being the settle bound).
  struct SweepContact {
    double w_nn, gap, target_gap, mu;
    Vec ra, rb;  // rb: the wall's velocity at the contact point for a boundary contact (no body b)
    typename ContactSet<dim>::Frame frame;
    typename ContactSet<dim>::Local impulse;
    typename ContactSet<dim>::TangentVec w_tn;
    typename ContactSet<dim>::TangentMat w_tt_inverse;
  };
  struct SweepHead {
    int a, b;      // bodies (b = -1 for a boundary)
    double bound;  // skipped while its bodies' drift bound is <= this (-inf: never)
  };
  std::vector<SweepContact> sweep_;
  // Rolling resistance (solve_contacts, docs/grains.md): set up only when some material pair has
  // mu_r > 0 (rolling_active_); per contact, its rolling data, in the rolling frame (2D: the spin; 3D:
  // the components on t1, t2). The blocks are those of the Delassus matrix over (p_t, M) and p_n:
  // u_t and the rolling velocity w_r = P^T (w_a - w_b) respond to the impulses through them.
  struct RollingContact {
    using TangentVec = typename ContactSet<dim>::TangentVec;
    using TangentMat = typename ContactSet<dim>::TangentMat;
    using Joint = Eigen::Matrix<double, 2 * (dim - 1), 2 * (dim - 1)>;
    double limit;      // mu_r a [m]; 0: no rolling resistance at this contact (nothing else set)
    double radius;     // a [m]
    TangentVec impulse;  // M [N m s]
    TangentVec w_rn;     // w_r per unit p_n
    TangentMat w_tt, w_tr, w_rt, w_rr, w_tt_inverse, w_rr_inverse;
    Joint joint_inverse;  // of [[W_tt, W_tr], [W_rt, W_rr]] (zero if singular)
    Spin wall_omega;      // the wall's angular velocity (boundary contact) [rad/s]
  };
  std::vector<RollingContact> roll_;
  bool rolling_active_ = false;
  std::vector<SweepHead> sweep_head_;
  std::vector<unsigned char> sweep_open_;
  // Marked partial sweeps (solve_contacts): one bit per contact, set when it must be tested again
  // (an update on one of its bodies since its last test), and per body its contacts (CSR)
  std::vector<std::uint64_t> sweep_marks_;
  std::vector<int> body_contact_start_, body_contacts_;
  // the sweep's order of the contacts, its body stamps, the list of unplaced contacts its build walks,
  // and the contacts' bodies it was built for
  // (solve_contacts, update_pair); work space, a function of the contacts
  std::vector<int> sweep_order_, sweep_stamp_, sweep_order_next_;
  std::vector<std::array<int, 2>> sweep_order_bodies_;
  bool sweep_order_built_ = false;  // sweep_order_ is an order for sweep_order_bodies_ (solve_contacts)
  // when to build that order (speed only: the sweeps are the same in any order): the last solve's
  // sweeps, contact updates and contacts
  int last_solve_sweeps_ = 0;
  long last_solve_updates_ = 0;
  long last_solve_contacts_ = 0;
  // every body, and every wall within the alert distance of a grain, slower than rest_speed tol / h0
  // at the start of the sub-step (substep)
  bool at_rest_ = false;
  // h0: the step's nominal sub-step, dt / n before any halving (step); the correction speed of an
  // overlap past the allowed one and the at-rest switch are taken over it, not over a halved h
  double nominal_h_ = 0.0;
  CorrectionWorkspace<dim> correction_;  // whole-network correction (SolverParameters::network_correction)
  NetworkWorkspace<dim> network_;  // whole-network accelerator (SolverParameters::network_solver)
  std::vector<int> cell_start_, cell_particles_, particle_cell_, cell_cursor_;
  std::vector<int> cell_wall_start_, cell_walls_;  // boundary elements per cell, encoded kind|index
  std::vector<std::vector<ContactCandidate<dim>>> thread_candidates_;  // a particle's wall contacts
  // periodic box: the wall image each candidate meets (the shift of the particle) and whether it is kept
  std::vector<std::vector<std::pair<Vec, bool>>> thread_candidate_shifts_;
  std::vector<std::size_t> thread_written_;  // contacts each thread's particle range found
  // Verlet list of the detection (neighbours.cpp): a cache, not state (never saved; whether it can
  // be used depends only on what it was built from, so a restarted run detects what the
  // uninterrupted one does). Per particle (CSR), the low 32 bits of the contact keys of the
  // particles (of higher index) within alert + skin, and of the boundary elements within alert +
  // 4 skin, at the last build, sorted; and what that build saw.
  bool neighbours_stale(double alert, double skin) const;
  void build_neighbours(double alert, double skin);
  void build_periodic_neighbours(double alert, double skin);  // in a periodic box (PeriodicBox)
  std::vector<int> neighbour_start_;
  std::vector<std::uint32_t> neighbour_key_;
  std::vector<std::vector<std::uint32_t>> thread_neighbours_;  // per chunk of particles, its lists (collect_in_order)
  std::vector<Vec> wall_image_moved_;  // per boundary element slid out of the span, its image's shift (a build's)
  std::vector<Vec> neighbour_x_, neighbour_points_;  // particle centres and wall points at the build
  std::vector<double> neighbour_radius_;
  std::vector<int> neighbour_body_;
  std::vector<unsigned char> neighbour_fixed_;  // bodies.fixed at the build (touch_rule; set_fixed_motion: stale)
  std::vector<std::array<int, 2>> neighbour_segments_;
  std::vector<std::array<int, 3>> neighbour_triangles_;
  double neighbour_alert_ = -1.0, neighbour_skin_ = -1.0;
  // Lees-Edwards box: the time of the last build (the images' shift since then) and per body the net
  // number of y periods its wraps crossed upwards since then (wrap_positions), for the displacement
  // test relative to the affine field (lees_neighbours_stale, neighbours.cpp)
  bool lees_neighbours_stale(double alert, double skin) const;
  double neighbour_time_ = 0.0;
  std::vector<int> lees_crossed_;
  long n_neighbour_builds_ = 0;
  std::vector<Vec> boundary_impulse_;
  std::vector<Spin> boundary_angular_impulse_;
  SavedState saved_;
  double last_h_ = 0.0;
};

}  // namespace grainflow::grains
