// Fixed (kinematic) bodies in a Lees-Edwards box (docs/grains.md, "Lees-Edwards boundaries", "Fixed
// bodies"; GrainSystem::check_lees_edwards): a fixed body at X with its imposed velocity V has, n
// periods up, the image X + n (L_y e_y + s(t) e_x) moving at V + n gamma_dot L_y e_x, s = gamma_dot
// L_y t (mod L_x), as a free grain's (Lees & Edwards 1972, J. Phys. C 5, 1921). 2D and 3D:
// - Detection: free grains around fixed single grains and a fixed two-sphere cluster near the y faces,
//   at 17 shifts from 0 to past L_x: the detected contacts are those of a brute-force search over every
//   pair and its images (no pair of two fixed bodies: touch_rule), the same gaps, normals and lever arms
//   to 1e-12 (m, 1, m: round-off of the positions).
// - A grain resting on the image of a fixed grain that moves at -gamma_dot L_y e_x (so that its image
//   across the top face is at rest, at a fixed x), under gravity along +y, with friction: it stays
//   (displacement < 1e-9 m, speed < 1e-6 r / h, the solver tolerance over the sub-step) and the set's
//   force report is its weight (to 1e-6 relative). Fails with the velocity jump left out for the
//   contacts with a fixed body (checked: the image slides under it by gamma_dot L_y, friction drags it).
// - An inelastic impact driven by the jump: a frictionless free grain at rest touching the image of a
//   fixed grain at rest, which moves at gamma_dot L_y e_x: after the impact (perfectly inelastic,
//   infinite mass of the fixed body) v = gamma_dot L_y (n.e_x) n, n the normal at contact, to the solver
//   tolerance over the sub-step (1e-6 r / h); the fixed grain keeps its velocity and its force report
//   is -m v / dt.
// - Momentum: a sheared box with fixed intruders (one at y_mid, kinematic ones near the faces): the
//   free grains' momentum changes per step by the wraps (-gamma_dot L_y sum_b n_b m_b along x) less the
//   impulses on the fixed sets (their force report times dt), to round-off (1e-12 of sum m |v|).
// - Restart: a sheared box with intruders saved and loaded mid-run (after and before y crossings) runs on
//   byte for byte as the uninterrupted run (save()), the fixed sets' force reports equal.
// - The Verlet list is exact: a gas on the affine field crossing the y faces, around fixed intruders (one
//   moving along x): at every sub-step the contacts are those of the brute-force search at its start
//   (pairs and gaps to 1e-12 m), the list reused over many sub-steps.
// - The kinetic stress counts the free bodies only; the sub-step rule counts the image of a fixed body
//   whose motion starts within the step; a fixed grain moving along x is met through a rebuilt list
//   (the staleness test counts its displacement). (Session 21 review.)
// - Refused: a fixed body moving along y, a fixed body whose centre is outside the y span, a fixed
//   group whose motion has a y velocity, a set free along y (free sets along x/z and rotating ones:
//   test_free_set_periodic.cpp); walls still.
// - A fixed two-sphere cluster spinning at 100 rad/s across the top face in place of the belt (session 22):
//   the momentum balance, the list at every sub-step and the restart as above.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "grainflow/core/error.hpp"
#include "helpers.hpp"

using namespace grainflow;
using namespace grainflow::grains;

using test::error_of;

namespace {

template <int dim>
using VecOf = typename Dim<dim>::Vec;

// A Lees-Edwards box [0, L]^dim (L = lengths), shear rate gamma_dot
template <int dim>
PeriodicBox<dim> sheared_box(const VecOf<dim>& lengths, double gamma_dot) {
  PeriodicBox<dim> box;
  for (int k = 0; k < dim; ++k) box.axis[std::size_t(k)] = true;
  box.hi = lengths;
  box.lees_edwards = true;
  box.shear_rate = gamma_dot;
  return box;
}

template <int dim>
VecOf<dim> vec(double x, double y, double z = 0.0) {
  VecOf<dim> v;
  v[0] = x;
  v[1] = y;
  if constexpr (dim == 3) v[2] = z;
  return v;
}

template <int dim>
struct Expected {
  double gap;
  VecOf<dim> normal, ra, rb;
};

// Every pair (i < j, other bodies, not both fixed) whose nearest image at the shift s is within
// `alert`: images n (L_y e_y + s e_x) + m L_x e_x (+ k L_z e_z), n in -1..1, m in -2..2, k in -1..1; the
// normal from the image of j to i, the lever arms from each body's own centre (the point on i, and on j
// unshifted).
template <int dim>
std::map<std::tuple<int, int>, Expected<dim>> brute_force(const GrainSystem<dim>& sys, const PeriodicBox<dim>& box,
                                                          double s, double alert) {
  using Vec = VecOf<dim>;
  const double lx = box.hi[0] - box.lo[0], ly = box.hi[1] - box.lo[1];
  const double lz = dim == 3 ? box.hi[dim - 1] - box.lo[dim - 1] : 0.0;
  std::map<std::tuple<int, int>, Expected<dim>> found;
  const int n = static_cast<int>(sys.n_particles());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const int a = sys.particles.body[i], b = sys.particles.body[j];
      if (a == b || (sys.bodies.fixed[a] && sys.bodies.fixed[b])) continue;
      const Vec xi = sys.particle_position(i), xj = sys.particle_position(j);
      Vec best = Vec::Constant(1e300);
      for (int ny = -1; ny <= 1; ++ny)
        for (int nx = -2; nx <= 2; ++nx)
          for (int nz = (dim == 3 ? -1 : 0); nz <= (dim == 3 ? 1 : 0); ++nz) {
            Vec d = xi - xj;
            d[0] -= ny * s + nx * lx;
            d[1] -= ny * ly;
            if constexpr (dim == 3) d[2] -= nz * lz;
            if (d.norm() < best.norm()) best = d;
          }
      const double ri = sys.particles.radius[i], rj = sys.particles.radius[j];
      const double g = best.norm() - ri - rj;
      if (!(g < alert)) continue;
      const Vec nrm = best / best.norm();
      found[{i, j}] = {g, nrm, Vec(xi - nrm * ri - sys.bodies.x[a]), Vec(xj + nrm * rj - sys.bodies.x[b])};
    }
  return found;
}

// The fixed pairs the brute force leaves out (both bodies fixed) that are within `alert`: a check that
// the set-ups test the rule
template <int dim>
int fixed_pairs_within(const GrainSystem<dim>& sys, const PeriodicBox<dim>& box, double s, double alert) {
  int count = 0;
  const int n = static_cast<int>(sys.n_particles());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const int a = sys.particles.body[i], b = sys.particles.body[j];
      if (a == b || !(sys.bodies.fixed[a] && sys.bodies.fixed[b])) continue;
      int image = 0;
      const VecOf<dim> d =
          box.sheared_nearest(VecOf<dim>(sys.particle_position(i) - sys.particle_position(j)), s, image);
      count += d.norm() - sys.particles.radius[i] - sys.particles.radius[j] < alert;
    }
  return count;
}

// The grains of the detection test: a jittered lattice of free grains (spacing 2.5 mm, r in [1, 1.15]
// mm), whose bottom row and a third of whose top row are fixed single grains (at rest, or moving along x:
// kinematic), and at one site of the top row a fixed two-sphere cluster straddling the top face (its
// members 0.55 mm, 0.45 mm either side of its centre along y; its image below overlaps the bottom row's
// fixed grains at some shifts, which must make no contact).
template <int dim>
GrainSystem<dim> lattice_with_fixed_bodies(const VecOf<dim>& lengths, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.05e-3, 0.05e-3), radius(1e-3, 1.15e-3);
  const double a = 2.5e-3;
  std::array<int, 3> n{int(std::lround(lengths[0] / a)), int(std::lround(lengths[1] / a)),
                       dim == 3 ? int(std::lround(lengths[dim - 1] / a)) : 1};
  GrainSystem<dim> sys;
  sys.set_friction(0, 0, 0.4);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        VecOf<dim> x = vec<dim>((i + 0.5) * a + jitter(rng), (j + 0.5) * a + jitter(rng), (k + 0.5) * a + jitter(rng));
        const bool edge_row = j == 0 || j == n[1] - 1;
        if (edge_row && j == n[1] - 1 && i == 2 && k == 0) {  // the cluster, its centre just inside the top
          x[1] = lengths[1] - 0.2e-3;
          const VecOf<dim> off = vec<dim>(0.0, 0.45e-3, 0.0);
          const int b = sys.add_cluster({VecOf<dim>(x - off), VecOf<dim>(x + off)}, {0.55e-3, 0.55e-3}, 2500, 0);
          sys.set_fixed(b, true);
          continue;
        }
        const int b = sys.add_grain(x, radius(rng), 2500, 0);
        if (j == 0 || (edge_row && (i + k) % 3 == 0)) {
          sys.set_fixed(b, true);
          if (i % 2 == 0) sys.bodies.v[std::size_t(b)][0] = 0.03 * (j == 0 ? 1.0 : -1.0);  // kinematic, along x
        }
      }
  return sys;
}

template <int dim>
void expect_detection_matches_brute_force(const VecOf<dim>& lengths, double gamma_dot) {
  GrainSystem<dim> sys = lattice_with_fixed_bodies<dim>(lengths, 11);
  const PeriodicBox<dim> box = sheared_box<dim>(lengths, gamma_dot);
  const double alert = 0.5 * sys.min_radius();
  const double lx = lengths[0], jump = gamma_dot * lengths[1];
  int with_fixed_across = 0, fixed_fixed = 0;
  for (int k = 0; k <= 16; ++k) {
    const double t = k * 0.0685 * lx / jump;  // s / L_x = 0.0685 k: 0 to 1.096, 17 shifts
    sys.time = t;
    sys.set_periodic(box);
    const double s = box.shift(t);
    const auto expected = brute_force(sys, box, s, alert);
    fixed_fixed += fixed_pairs_within(sys, box, s, alert);
    ASSERT_TRUE(sys.step(1e-9).converged);
    const auto& cs = sys.contacts();
    for (std::size_t c = 0; c < cs.size(); ++c)
      EXPECT_TRUE(expected.count({cs.particle[c], cs.other[c]}))
          << "t = " << t << ": pair " << cs.particle[c] << " (body " << cs.body_a[c] << ", fixed "
          << int(sys.bodies.fixed[cs.body_a[c]]) << "), " << cs.other[c] << " (body " << cs.body_b[c] << ", fixed "
          << int(sys.bodies.fixed[cs.body_b[c]]) << "), gap " << cs.gap[c] << " not expected";
    ASSERT_EQ(cs.size(), expected.size()) << "t = " << t;
    for (std::size_t c = 0; c < cs.size(); ++c) {
      const std::tuple<int, int> key{cs.particle[c], cs.other[c]};
      ASSERT_EQ(cs.kind[c], ContactKind::particle);
      ASSERT_TRUE(expected.count(key)) << "t = " << t << ": pair " << cs.particle[c] << ", " << cs.other[c];
      const Expected<dim>& e = expected.at(key);
      EXPECT_NEAR(cs.gap[c], e.gap, 1e-12) << "t = " << t;
      for (int q = 0; q < dim; ++q) {
        EXPECT_NEAR(cs.frame[c](q, 0), e.normal[q], 1e-12) << "t = " << t << ", axis " << q;
        EXPECT_NEAR(cs.ra[c][q], e.ra[q], 1e-12) << "t = " << t << ", axis " << q;
        EXPECT_NEAR(cs.rb[c][q], e.rb[q], 1e-12) << "t = " << t << ", axis " << q;
      }
      const bool fixed = sys.bodies.fixed[cs.body_a[c]] || sys.bodies.fixed[cs.body_b[c]];
      with_fixed_across += fixed && std::abs(sys.particle_position(cs.particle[c])[1] -
                                             sys.particle_position(cs.other[c])[1]) > lengths[1] / 2;
    }
  }
  EXPECT_GT(with_fixed_across, 8) << "few contacts with a fixed body through the sheared images";  // 12 (2D), 22 (3D)
  EXPECT_GT(fixed_fixed, 0) << "no two fixed bodies within the alert distance (the touch rule is not tested)";
  std::printf("[ fixed    ] %dD: %d contacts with a fixed body across y, %d fixed pairs within the alert distance\n",
              dim, with_fixed_across, fixed_fixed);
}

// A free grain of radius r resting, under gravity g e_y, on the image across the top face of a fixed
// grain (radius r, centre 0.5 r above the bottom face) that moves at -gamma_dot L_y e_x: the image is
// then at rest (x_F - gamma_dot L_y t + s(t) = x_F mod L_x), the free grain on top of it (below it,
// gravity pointing up) with friction 0.5. The fixed grain crosses the x face during the run.
template <int dim>
void expect_grain_rests_on_the_image(double gamma_dot) {
  const double lx = 0.2, ly = 0.1, r = 0.01, g = 9.81, dt = 1e-3, jump = gamma_dot * ly;
  const double t0 = 0.37;  // s(t0) = 0.037 gamma_dot / (1 1/s) m, not 0: the image at x_F + s(t0)
  const PeriodicBox<dim> box = sheared_box<dim>(vec<dim>(lx, ly, 0.1), gamma_dot);
  const VecOf<dim> fixed_x = vec<dim>(0.01, 0.5 * r, 0.05);
  const VecOf<dim> free_x = vec<dim>(0.01 + box.shift(t0), ly + 0.5 * r - 2 * r, 0.05);
  GrainSystem<dim> sys;
  sys.set_friction(0, 0, 0.5);
  sys.gravity = vec<dim>(0.0, g, 0.0);
  sys.add_grain(fixed_x, r, 2500, 0, vec<dim>(-jump, 0.0, 0.0));
  sys.set_fixed(0, true);
  sys.add_grain(free_x, r, 2500, 0);
  sys.time = t0;
  sys.set_periodic(box);
  const double m = sys.mass(1);
  int x_wraps = 0;
  double last_x = fixed_x[0];
  for (int k = 0; k < 200; ++k) {
    ASSERT_TRUE(sys.step(dt).converged) << "step " << k;
    const double h = sys.last_substep();
    EXPECT_LT((sys.bodies.x[1] - free_x).norm(), 1e-9) << "step " << k;
    EXPECT_LT(sys.bodies.v[1].norm(), 1e-6 * r / h) << "step " << k;  // the solver tolerance over the sub-step
    ASSERT_EQ(sys.fixed_force.size(), 1u);
    EXPECT_NEAR(sys.fixed_force[0][1], m * g, 1e-6 * m * g) << "step " << k;
    EXPECT_NEAR(sys.fixed_force[0][0], 0.0, 1e-6 * m * g) << "step " << k;
    EXPECT_EQ(sys.bodies.v[0][0], -jump);  // the fixed grain keeps its velocity
    EXPECT_EQ(sys.bodies.v[0][1], 0.0);
    EXPECT_EQ(sys.bodies.x[0][1], fixed_x[1]);  // and its height: not wrapped across y
    x_wraps += std::abs(sys.bodies.x[0][0] - last_x) > lx / 2;
    last_x = sys.bodies.x[0][0];
  }
  EXPECT_EQ(x_wraps, gamma_dot > 0 ? 1 : 0) << "the fixed grain should cross the x face once";
}

// A frictionless free grain at rest touching the image (across the top face) of a fixed grain at rest:
// the image moves at J = gamma_dot L_y e_x into it, n (from the image to the grain) at angle theta
// below the x axis (3D: tilted out of the xy plane too)
template <int dim>
void expect_inelastic_impact_with_the_image() {
  const double lx = 0.2, ly = 0.1, gamma_dot = 2.0, r = 0.01, dt = 1e-4, jump = gamma_dot * ly, t0 = 0.37;
  const double theta = std::numbers::pi / 6;
  VecOf<dim> n = vec<dim>(std::cos(theta), -std::sin(theta), 0.3);
  n /= n.norm();
  const VecOf<dim> lengths = vec<dim>(lx, ly, 0.1);
  const PeriodicBox<dim> box = sheared_box<dim>(lengths, gamma_dot);
  const VecOf<dim> fixed_x = vec<dim>(0.1, 0.002, 0.05);
  VecOf<dim> image = fixed_x;
  image[0] += box.shift(t0);
  image[1] += ly;
  const VecOf<dim> free_x = image + 2 * r * n;  // inside the box: y = 0.092
  GrainSystem<dim> sys;
  sys.add_grain(fixed_x, r, 2500, 0);
  sys.set_fixed(0, true);
  sys.add_grain(free_x, r, 2500, 0);
  sys.time = t0;
  sys.set_periodic(box);
  ASSERT_TRUE(sys.step(dt).converged);
  const double h = sys.last_substep(), tolerance = 1e-6 * r / h;
  const VecOf<dim> expected = jump * n[0] * n;
  for (int k = 0; k < dim; ++k) {
    EXPECT_NEAR(sys.bodies.v[1][k], expected[k], tolerance) << k;
    EXPECT_EQ(sys.bodies.v[0][k], 0.0) << k;
  }
  // the normal velocity relative to the image is nil, and the impulse is the fixed set's force report
  EXPECT_NEAR((sys.bodies.v[1] - jump * VecOf<dim>::Unit(0)).dot(n), 0.0, tolerance);
  const double m = sys.mass(1);
  for (int k = 0; k < dim; ++k) EXPECT_NEAR(sys.fixed_force[0][k] * dt, -m * sys.bodies.v[1][k], 1e-12 * m * jump) << k;
  EXPECT_EQ(sys.bodies.x[0], fixed_x);
}

// A sheared box (on the affine field plus random velocities) with fixed bodies: an intruder of 2.5 r
// at the middle (group 0), and kinematic grains near the bottom face moving along x (group 1); or, with
// `cluster` (session 22), in their place a fixed two-sphere cluster spinning at 100 rad/s about z whose
// members cross the top face (group 1). (Not both: through the y faces the belt's images pass 2.35 mm from
// the cluster's centre, too close for a free grain between them, which the two imposed motions then
// pinch: an infeasible contact problem, the solve not converging; session 21's attempt, traced.)
template <int dim>
GrainSystem<dim> box_with_intruders(const VecOf<dim>& lengths, double gamma_dot, double vy, std::uint32_t seed,
                                    bool cluster = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> radius(0.9e-3, 1.05e-3), speed(-0.05, 0.05), jitter(-0.1e-3, 0.1e-3);
  const double a = 2.5e-3, y_mid = 0.5 * lengths[1];
  const VecOf<dim> centre = 0.5 * lengths;
  const double r_intruder = 2.5e-3;
  std::array<int, 3> n{int(std::lround(lengths[0] / a)), int(std::lround(lengths[1] / a)),
                       dim == 3 ? int(std::lround(lengths[dim - 1] / a)) : 1};
  GrainSystem<dim> sys;
  sys.set_friction(0, 0, 0.5);
  const int intruder = sys.add_grain(centre, r_intruder, 2500, 0);
  sys.set_fixed_group(intruder, 0);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const VecOf<dim> x =
            vec<dim>((i + 0.5) * a + jitter(rng), (j + 0.5) * a + jitter(rng), (k + 0.5) * a + jitter(rng));
        if ((x - centre).norm() < r_intruder + 1.3e-3) continue;
        if (cluster && j == n[1] - 1 && i == 1 && k == 0) {  // the spinning cluster, its members crossing the top face
          const VecOf<dim> c = vec<dim>(x[0], lengths[1] - 1.0e-3, x[dim - 1]), off = vec<dim>(0.55e-3, 0.0, 0.0);
          const int b = sys.add_cluster({VecOf<dim>(c - off), VecOf<dim>(c + off)}, {0.5e-3, 0.5e-3}, 2500, 0);
          sys.bodies.omega[std::size_t(b)].setZero();
          sys.bodies.omega[std::size_t(b)][dim == 2 ? 0 : 2] = 100.0;  // [rad/s] about z
          sys.set_fixed_group(b, 1);
          continue;
        }
        const bool kinematic = !cluster && j == 0 && (i + k) % 4 == 1;
        VecOf<dim> v = VecOf<dim>::Zero();
        if (kinematic) {
          v[0] = 0.2 * gamma_dot * lengths[1];
        } else {
          for (int q = 0; q < dim; ++q) v[q] = speed(rng);
          v[0] += gamma_dot * (x[1] - y_mid);
          v[1] += vy;
        }
        const int b = sys.add_grain(x, radius(rng), 2500, 0, v);
        if (kinematic) sys.set_fixed_group(b, 1);
      }
  return sys;
}

template <int dim>
void expect_momentum_balance(const VecOf<dim>& lengths, bool cluster = false) {
  const double gamma_dot = 20.0, ly = lengths[1], jump = gamma_dot * ly, dt = 1e-3;
  GrainSystem<dim> sys = box_with_intruders<dim>(lengths, gamma_dot, 0.0, 5, cluster);
  sys.set_periodic(sheared_box<dim>(lengths, gamma_dot));
  auto momentum = [&] {
    VecOf<dim> q = VecOf<dim>::Zero();
    double scale = 0;
    for (std::size_t b = 0; b < sys.n_bodies(); ++b) {
      const double m = sys.mass(int(b));  // a fixed body has a mass, but its velocity is constant here
      q += m * sys.bodies.v[b];
      scale += m * sys.bodies.v[b].norm();
    }
    return std::pair{q, scale};
  };
  int wraps = 0, on_intruder = 0, through_image = 0;
  double force_on_intruder = 0.0;
  for (int k = 0; k < 200; ++k) {
    const auto before = sys.bodies.x;
    const auto [pa, scale] = momentum();
    ASSERT_TRUE(sys.step(dt).converged);
    const VecOf<dim> pb = momentum().first;
    VecOf<dim> expected = VecOf<dim>::Zero();
    for (std::size_t b = 0; b < sys.n_bodies(); ++b) {
      const double dy = sys.bodies.x[b][1] - before[b][1];
      const int n = dy < -ly / 2 ? 1 : (dy > ly / 2 ? -1 : 0);
      expected[0] -= n * jump * sys.mass(int(b));
      wraps += n != 0;
    }
    ASSERT_EQ(sys.fixed_force.size(), 2u);
    for (const VecOf<dim>& f : sys.fixed_force) expected -= f * dt;
    for (int q = 0; q < dim; ++q)
      EXPECT_NEAR(pb[q] - pa[q], expected[q], 1e-12 * scale) << "step " << k << ", axis " << q;
    force_on_intruder += sys.fixed_force[0].norm();
    const auto& cs = sys.contacts();
    for (std::size_t c = 0; c < cs.size(); ++c) {
      if (cs.impulse[c][0] == 0.0) continue;
      on_intruder += cs.body_a[c] == 0 || cs.body_b[c] == 0;
      const bool fixed = sys.bodies.fixed[cs.body_a[c]] || sys.bodies.fixed[cs.body_b[c]];
      through_image +=
          fixed && std::abs(sys.particle_position(cs.particle[c])[1] - sys.particle_position(cs.other[c])[1]) > ly / 2;
    }
  }
  // (coverage; with the cluster in place of the belt: 7 / 36 wraps, 10 / 17 contacts on the intruder, 1 / 1
  // through the images, 2D / 3D)
  EXPECT_GT(wraps, cluster ? 5 : 10);
  EXPECT_GT(on_intruder, cluster ? 5 : 10);   // active contacts at the steps' last sub-steps: 23 (2D), 53 (3D)
  EXPECT_GT(through_image, cluster ? 0 : 5);  // with a fixed body through the images: 6 (2D), 17 (3D)
  EXPECT_GT(force_on_intruder, 0.0);
  std::printf(
      "[ fixed    ] %dD: %d wraps, %d active contacts on the intruder, %d with a fixed body through the images\n", dim,
      wraps, on_intruder, through_image);
}

template <int dim>
void expect_list_exact_at_every_substep(const VecOf<dim>& lengths, int n_steps, bool cluster = false) {
  const double gamma_dot = 60.0, h = 2e-5;
  GrainSystem<dim> sys = box_with_intruders<dim>(lengths, gamma_dot, 0.15, 7, cluster);
  sys.set_friction(0, 0, 0.3);
  const PeriodicBox<dim> box = sheared_box<dim>(lengths, gamma_dot);
  sys.set_periodic(box);
  const double alert = 0.5 * sys.min_radius();
  int n_contacts = 0, n_fixed_across = 0, n_crossings = 0;
  for (int k = 0; k < n_steps; ++k) {
    std::vector<VecOf<dim>> x(sys.n_particles());
    for (std::size_t p = 0; p < x.size(); ++p) x[p] = sys.particle_position(int(p));
    const auto expected = brute_force(sys, box, box.shift(sys.time), alert);
    const StepReport r = sys.step(h);
    ASSERT_TRUE(r.converged);
    ASSERT_EQ(r.n_substeps, 1) << "step " << k;
    const auto& cs = sys.contacts();
    std::map<std::tuple<int, int>, double> found;
    for (std::size_t c = 0; c < cs.size(); ++c) found[{cs.particle[c], cs.other[c]}] = cs.gap[c];
    ASSERT_EQ(found.size(), expected.size()) << "step " << k;
    for (const auto& [key, e] : expected) {
      ASSERT_TRUE(found.count(key)) << "step " << k << ": pair " << std::get<0>(key) << ", " << std::get<1>(key)
                                    << " (gap " << e.gap << " m) missed";
      EXPECT_NEAR(found[key], e.gap, 1e-12) << "step " << k;
      const int a = sys.particles.body[std::get<0>(key)], b = sys.particles.body[std::get<1>(key)];
      n_fixed_across += (sys.bodies.fixed[a] || sys.bodies.fixed[b]) &&
                        std::abs(x[std::get<0>(key)][1] - x[std::get<1>(key)][1]) > lengths[1] / 2;
    }
    n_contacts += int(expected.size());
    for (std::size_t p = 0; p < x.size(); ++p)
      n_crossings += std::abs(sys.particle_position(int(p))[1] - x[p][1]) > lengths[1] / 2;
  }
  EXPECT_GT(n_contacts, 5 * n_steps);
  EXPECT_GT(n_fixed_across, cluster ? 0 : n_steps / 10);
  EXPECT_GT(n_crossings, 5);
  EXPECT_LT(sys.n_neighbour_builds(), n_steps / 4);
  std::printf(
      "[ fixed    ] %dD: %d sub-steps, %ld list builds, %d contacts, %d with a fixed body across y, %d crossings\n",
      dim, n_steps, sys.n_neighbour_builds(), n_contacts, n_fixed_across, n_crossings);
}

// The box with intruders (a gas on the affine field plus 0.15 m/s along y, crossing the y faces) run 150
// steps, saved, loaded into a fresh system (the box set again: not in checkpoints) and both run 150 more:
// the same state byte for byte (save()), y crossings before and after the checkpoint.
template <int dim>
void expect_restart_bit_for_bit(const VecOf<dim>& lengths, bool cluster = false) {
  const double gamma_dot = 30.0, dt = 2e-4;
  const PeriodicBox<dim> box = sheared_box<dim>(lengths, gamma_dot);
  GrainSystem<dim> first = box_with_intruders<dim>(lengths, gamma_dot, 0.15, 9, cluster);
  first.set_periodic(box);
  int crossings = 0;
  auto step = [&](GrainSystem<dim>& s, bool count) {
    const auto before = s.bodies.x;
    ASSERT_TRUE(s.step(dt).converged);
    if (!count) return;
    for (std::size_t b = 0; b < s.n_bodies(); ++b)
      crossings += std::abs(s.bodies.x[b][1] - before[b][1]) > lengths[1] / 2;
  };
  for (int k = 0; k < 150; ++k) step(first, true);
  EXPECT_GT(crossings, 0) << "no grain crossed a y face before the checkpoint";
  std::stringstream checkpoint;
  first.save(checkpoint);
  GrainSystem<dim> resumed;
  resumed.load(checkpoint);
  resumed.set_periodic(box);
  const int crossings_before = crossings;
  double force = 0.0;  // the fixed sets' force reports, equal at every step
  for (int k = 0; k < 150; ++k) {
    step(first, true);
    step(resumed, false);
    ASSERT_EQ(first.fixed_force.size(), 2u);
    ASSERT_EQ(resumed.fixed_force.size(), 2u);
    for (std::size_t g = 0; g < 2; ++g) {
      EXPECT_TRUE(first.fixed_force[g] == resumed.fixed_force[g]) << "step " << k << ", group " << g;
      force += first.fixed_force[g].norm();
    }
  }
  EXPECT_GT(crossings, crossings_before) << "no grain crossed a y face after the checkpoint";
  EXPECT_GT(force, 0.0) << "no contact with the fixed sets after the checkpoint";
  std::stringstream a, b;
  first.save(a);
  resumed.save(b);
  EXPECT_TRUE(a.str() == b.str());
}
}  // namespace

TEST(LeesEdwardsFixed, DetectionMatchesABruteForceOverTheShearedImages2D) {
  expect_detection_matches_brute_force<2>(Vec2(0.03, 0.02), 7.0);
}

TEST(LeesEdwardsFixed, DetectionMatchesABruteForceOverTheShearedImages3D) {
  expect_detection_matches_brute_force<3>(Vec3(0.02, 0.015, 0.0125), 7.0);
}

TEST(LeesEdwardsFixed, GrainRestsOnTheShiftedImageOfAFixedGrain2D) {
  expect_grain_rests_on_the_image<2>(1.0);
  expect_grain_rests_on_the_image<2>(-1.0);
}

TEST(LeesEdwardsFixed, GrainRestsOnTheShiftedImageOfAFixedGrain3D) {
  expect_grain_rests_on_the_image<3>(1.0);
  expect_grain_rests_on_the_image<3>(-1.0);
}

TEST(LeesEdwardsFixed, VelocityJumpDrivesAnInelasticImpactWithAFixedGrainsImage2D) {
  expect_inelastic_impact_with_the_image<2>();
}

TEST(LeesEdwardsFixed, VelocityJumpDrivesAnInelasticImpactWithAFixedGrainsImage3D) {
  expect_inelastic_impact_with_the_image<3>();
}

TEST(LeesEdwardsFixed, ForceOnTheIntrudersBalancesTheBoxsMomentum2D) { expect_momentum_balance<2>(Vec2(0.03, 0.02)); }

TEST(LeesEdwardsFixed, ForceOnTheIntrudersBalancesTheBoxsMomentum3D) {
  expect_momentum_balance<3>(Vec3(0.02, 0.015, 0.0125));
}

TEST(LeesEdwardsFixed, VerletListHoldsEveryPairAtEverySubStep2D) {
  expect_list_exact_at_every_substep<2>(Vec2(0.03, 0.02), 2000);
}

TEST(LeesEdwardsFixed, VerletListHoldsEveryPairAtEverySubStep3D) {
  expect_list_exact_at_every_substep<3>(Vec3(0.02, 0.015, 0.0125), 400);
}

TEST(LeesEdwardsFixed, RestartIsBitForBitAcrossYFaceCrossings2D) { expect_restart_bit_for_bit<2>(Vec2(0.03, 0.02)); }

TEST(LeesEdwardsFixed, RestartIsBitForBitAcrossYFaceCrossings3D) {
  expect_restart_bit_for_bit<3>(Vec3(0.02, 0.015, 0.0125));
}

// The same with a fixed cluster spinning at 100 rad/s across the top face in place of the belt (session 22;
// its members met through their images: the momentum to 1e-12, the list at every sub-step, the restart)
TEST(LeesEdwardsFixed, ForceOnASpinningClusterAcrossTheTopFaceBalancesTheBoxsMomentum2D) {
  expect_momentum_balance<2>(Vec2(0.03, 0.02), true);
}

TEST(LeesEdwardsFixed, ForceOnASpinningClusterAcrossTheTopFaceBalancesTheBoxsMomentum3D) {
  expect_momentum_balance<3>(Vec3(0.02, 0.015, 0.0125), true);
}

TEST(LeesEdwardsFixed, VerletListHoldsEveryPairAroundASpinningClusterAcrossTheTopFace2D) {
  expect_list_exact_at_every_substep<2>(Vec2(0.03, 0.02), 2000, true);
}

TEST(LeesEdwardsFixed, VerletListHoldsEveryPairAroundASpinningClusterAcrossTheTopFace3D) {
  expect_list_exact_at_every_substep<3>(Vec3(0.02, 0.015, 0.0125), 1200, true);
}

TEST(LeesEdwardsFixed, RestartWithASpinningClusterAcrossTheTopFaceIsBitForBit2D) {
  expect_restart_bit_for_bit<2>(Vec2(0.03, 0.02), true);
}

TEST(LeesEdwardsFixed, RestartWithASpinningClusterAcrossTheTopFaceIsBitForBit3D) {
  expect_restart_bit_for_bit<3>(Vec3(0.02, 0.015, 0.0125), true);
}

TEST(LeesEdwardsFixed, UnsupportedFixedSetUpsAreRefused) {
  const PeriodicBox<2> box = sheared_box<2>(Vec2(0.2, 0.1), 1.0);
  auto with_fixed = [](const Vec2& x, const Vec2& v) {
    GrainSystem<2> sys;
    sys.add_grain(x, 0.01, 2500, 0, v);
    sys.set_fixed(0, true);
    return sys;
  };
  GrainSystem<2> moving_y = with_fixed(Vec2(0.05, 0.05), Vec2(0.1, 0.2));
  std::string e = error_of([&] { moving_y.set_periodic(box); });
  EXPECT_NE(e.find("body 0 is fixed with a velocity along y"), std::string::npos) << e;
  GrainSystem<2> outside = with_fixed(Vec2(0.05, 0.12), Vec2(0.1, 0.0));
  e = error_of([&] { outside.set_periodic(box); });
  EXPECT_NE(e.find("body 0 is fixed with its centre at y = 0.12"), std::string::npos) << e;
  // a motion set after the box: refused at the next step
  GrainSystem<2> motion = with_fixed(Vec2(0.05, 0.05), Vec2::Zero());
  motion.set_periodic(box);
  GrainSystem<2>::FixedMotion m;
  m.velocity = Vec2(0.0, 0.1);
  m.start = 1.0;
  motion.set_fixed_motion(0, m);
  e = error_of([&] { motion.step(1e-3); });
  EXPECT_NE(e.find("fixed group 0 has a velocity along y"), std::string::npos) << e;
  GrainSystem<2> free = with_fixed(Vec2(0.05, 0.05), Vec2::Zero());
  free.set_periodic(box);
  GrainSystem<2>::FixedMotion f;
  f.free = {false, true};
  e = error_of([&] { free.set_fixed_motion(0, f); });
  EXPECT_NE(e.find("free along y, the Lees-Edwards box's gradient axis"), std::string::npos) << e;
  // walls: still refused
  GrainSystem<2> walled;
  walled.add_grain(Vec2(0.05, 0.05), 0.01, 2500, 0);
  test::add_floor(walled, 0.05);
  e = error_of([&] { walled.set_periodic(box); });
  EXPECT_NE(e.find("has no walls"), std::string::npos) << e;
  // a fixed body at rest in the span is accepted, and a velocity along x
  GrainSystem<2> ok = with_fixed(Vec2(0.05, 0.0), Vec2(0.3, 0.0));
  EXPECT_NO_THROW(ok.set_periodic(box));
  EXPECT_NO_THROW(ok.step(1e-3));
}

// The kinetic stress (GrainSystem::kinetic_stress, docs/grains.md "Lees-Edwards boundaries") is that of
// the free bodies: (1/A) m v' v'^T, v' = v - gamma_dot (y - y_mid) e_x. A fixed grain at rest off y_mid
// (so v' = -gamma_dot (y - y_mid) e_x != 0 for it) adds nothing: its velocity is imposed, its mass (kept
// by set_fixed) plays no part. Exact up to round-off (1e-12 relative). Fails when the fixed body is
// counted (it would add m_F (gamma_dot 0.03 m)^2 / A to xx, 0.09 m_F / A, of the order of the free part).
TEST(LeesEdwardsFixed, KineticStressLeavesTheFixedBodiesOut) {
  const double lx = 0.2, ly = 0.1, gamma_dot = 10.0, r = 0.01;
  GrainSystem<2> sys;
  sys.add_grain(Vec2(0.05, 0.08), r, 2500, 0);  // fixed, at rest, 0.03 m above y_mid
  sys.set_fixed(0, true);
  sys.add_grain(Vec2(0.15, 0.03), r, 2500, 0, Vec2(0.3, 0.1));  // free
  sys.set_periodic(sheared_box<2>(Vec2(lx, ly), gamma_dot));
  ASSERT_GT(sys.bodies.inverse_mass[0], 0.0);  // the fixed grain has a mass
  const Vec2 v(0.3 - gamma_dot * (0.03 - 0.05), 0.1);
  const Eigen::Matrix2d expected = sys.mass(1) * v * v.transpose() / (lx * ly);
  const Eigen::Matrix2d sigma = sys.kinetic_stress();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(sigma(i, j), expected(i, j), 1e-12 * expected.norm()) << i << j;
}

// The sub-step rule (docs/grains.md, "Lees-Edwards boundaries", "Sub-steps and rest": n = ceil(8 v_max dt
// / r_min), the images near a y face counted at v -+ gamma_dot L_y e_x): a fixed grain at rest near the
// top face whose motion V = -0.7 m/s e_x starts within the step. Its image below moves at V - gamma_dot
// L_y e_x, |V| + 1 m/s = 1.7 m/s relative to grains at rest near the bottom face, from the motion's start
// on: n = ceil(8 x 1.7 x 5e-3 / 0.01) = 7. Counting the image at the body's velocity at the step's start
// (0) alone gives max(|V|, 1 m/s): n = 4 (fails so, checked).
TEST(LeesEdwardsFixed, SubStepRuleCountsTheImageOfAFixedBodyWhoseMotionStartsInTheStep) {
  const double lx = 0.2, ly = 0.1, gamma_dot = 10.0, r = 0.01, dt = 5e-3, speed = 0.7;
  GrainSystem<2> sys;
  sys.add_grain(Vec2(0.05, ly - 0.5 * r), r, 2500, 0);
  sys.set_fixed(0, true);
  sys.add_grain(Vec2(0.15, 0.05), r, 2500, 0);  // free, at rest, far from it
  sys.set_periodic(sheared_box<2>(Vec2(lx, ly), gamma_dot));
  GrainSystem<2>::FixedMotion m;
  m.velocity = Vec2(-speed, 0.0);
  m.start = 0.5 * dt;
  sys.set_fixed_motion(0, m);
  const StepReport report = sys.step(dt);
  const int expected = static_cast<int>(std::ceil(8.0 * (speed + gamma_dot * ly) * dt / r));
  EXPECT_EQ(expected, 7);
  EXPECT_EQ(report.n_substeps, expected);
  EXPECT_EQ(sys.bodies.v[0][0], -speed);  // the motion started within the step
}

// The Verlet list's staleness test counts a fixed body's own displacement (lees_neighbours_stale): a
// fixed grain moving at V = 1 m/s along x at y_mid (where the affine field is 0) towards a free grain at
// rest 3 r ahead (beyond the alert distance and skin, 0.5 r each: not listed at the first build), in a
// slowly sheared box (gamma_dot = 0.1 1/s: the affine term alone would rebuild the list only after 1.8 s).
// The grains must meet (frictionless, perfectly inelastic, infinite mass of the fixed grain): the free
// grain then moves at V e_x (to the solver tolerance over the sub-step, 1e-6 r / h) and never overlaps
// the fixed one by more than the tolerance. Fails when the fixed bodies' displacements are left out of
// the test (the fixed grain passes through the free one, checked).
template <int dim>
void expect_moving_fixed_grain_met_through_a_fresh_list() {
  const double r = 0.01, speed = 1.0, dt = 1e-3, gamma_dot = 0.1;
  const PeriodicBox<dim> box = sheared_box<dim>(vec<dim>(0.2, 0.1, 0.1), gamma_dot);
  GrainSystem<dim> sys;
  sys.add_grain(vec<dim>(0.05, 0.05, 0.05), r, 2500, 0, vec<dim>(speed, 0.0, 0.0));
  sys.set_fixed(0, true);
  sys.add_grain(vec<dim>(0.05 + 5 * r, 0.05, 0.05), r, 2500, 0);
  sys.set_periodic(box);
  const double tolerance = 1e-6 * r;  // the solver's default tolerance [m], as in the tests above
  for (int k = 0; k < 60; ++k) {
    ASSERT_TRUE(sys.step(dt).converged) << "step " << k;
    EXPECT_GT((sys.bodies.x[1] - sys.bodies.x[0]).norm(), 2 * r - tolerance) << "step " << k;
  }
  const double h = sys.last_substep();
  EXPECT_NEAR(sys.bodies.v[1][0], speed, 1e-6 * r / h);
  for (int q = 1; q < dim; ++q) EXPECT_NEAR(sys.bodies.v[1][q], 0.0, 1e-6 * r / h) << q;
  EXPECT_GT(sys.bodies.x[1][0], 0.05 + 5 * r + 0.02);  // pushed ahead (the fixed grain moved 0.06 m)
}

TEST(LeesEdwardsFixed, FixedGrainMovingAlongXIsMetThroughAFreshList2D) {
  expect_moving_fixed_grain_met_through_a_fresh_list<2>();
}

TEST(LeesEdwardsFixed, FixedGrainMovingAlongXIsMetThroughAFreshList3D) {
  expect_moving_fixed_grain_met_through_a_fresh_list<3>();
}
