// The fluid's torque on a named boundary, fluid::Solver::torque(name, centre) (docs/fluid.md "Running, output,
// restart"): the moment sum_a (x_a - c) x f_a of the node forces f_a that force(name) sums (the consistent reactions
// plus the pressure on the wall's solid share).
//
// (a) Taylor-Couette flow in the Stokes limit (e.g. Batchelor 1967, "An Introduction to Fluid Dynamics", section 4.5;
//     Landau & Lifshitz, "Fluid Mechanics", section 18): between concentric cylinders R1 < r < R2, the inner turning
//     at Omega, the outer at rest, u_theta = A r + B / r, A = -Omega R1^2 / (R2^2 - R1^2), B = Omega R1^2 R2^2 / (R2^2
//     - R1^2), the stress sigma_r_theta = -2 mu B / r^2 and the torque of the fluid on the inner cylinder per unit
//     length T = -4 pi mu Omega R1^2 R2^2 / (R2^2 - R1^2) (on the outer one -T). R1 = 0.5, R2 = 1, mu = 1, Omega = 1:
//     T = -4 pi / 3. Steady Stokes, symmetric stress form, the polygonal annulus of the structured (r, theta) box
//     (n_r cells across, 8 n_r around: h = 0.125, 0.0625, 0.03125), its nodes on the circles, the inner wall's
//     velocity Omega e_z x x at its nodes. Asserted: the error of the finest mesh < 1e-3 and the order of the two
//     finest > 1.8 (P1 reactions of a polygonal wall: second order), the outer cylinder's torque -T at the same
//     tolerance, about the origin. Measured (2026-12-16): see the printed line and docs/fluid.md's table.
//     The Laplacian viscous form (the default) has the reaction of mu grad u . n - p n (the pseudo-traction), whose
//     moment on the inner cylinder is 2 pi R1^2 mu u_theta'(R1) = 2 pi R1^2 mu (A - B / R1^2) = -5 pi / 6 here, not
//     the stress's -4 pi / 3: asserted to the same tolerance (what docs/fluid.md says of the Laplacian form); the outer
//     cylinder, at rest, has the stress's +4 pi / 3 with this form too (measured 2.0e-4, asserted 1e-3).
//     3D: the same annulus as a hollow cylinder of height H = 0.5 periodic along z (2 cells, Kuhn tetrahedra): T_z = T
//     H, x and y components zero (asserted 1e-10 of |T H|, measured 2e-15: the annulus' reactions cancel around the
//     axis), n_r = 16 (16 x 128 x 2 cells).
// (b) Consistency: torque(name, c') = torque(name, c) - (c' - c) x force(name) to round-off (1e-12 of |T| + |c' - c|
//     |F|), with a flow that has a force (the inner wall translating as well as turning, 3D about a tilted axis) and a
//     porosity < 1 at the walls, so that the solid share's pressure is in both.
// Breaking torque() (measured 2026-12-16): the arm x_a + c instead of x_a - c fails (b) (the centres disagree by 2 (c'
// - c) x F); leaving the solid share's pressure out fails (b) (the force keeps it); the sign of f_a fails (a).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "grainflow/fluid/solver.hpp"
#include "grainflow/mesh/mesh.hpp"

using namespace grainflow;
using namespace grainflow::fluid;
using grainflow::mesh::Mesh;

namespace {

constexpr double pi = std::numbers::pi;
constexpr double R1 = 0.5, R2 = 1.0, H = 0.5;

// An annulus R1 < r < R2 (3D: a hollow cylinder 0 < z < H) from the structured box in (r, theta, z) index space, its
// theta = 2 pi nodes merged with the theta = 0 ones: the inner circle is "inner", the outer "outer" (3D: the end caps
// "back" z = 0 and "front" z = H). n = {cells across, cells around[, along z]}.
template <int dim>
Mesh<dim> annulus(const std::array<int, dim>& n) {
  const auto box = mesh::structured_box<dim>(Vec<dim>::Zero(), Vec<dim>::Ones(), n);
  const int nx = n[0], ny = n[1];
  auto i_of = [&](int o) { return o % (nx + 1); };
  auto j_of = [&](int o) { return (o / (nx + 1)) % (ny + 1); };
  auto k_of = [&](int o) { return o / ((nx + 1) * (ny + 1)); };
  const int n_box = static_cast<int>(box.nodes().size());
  std::vector<int> new_id(box.nodes().size(), -1);
  std::vector<Vec<dim>> x;
  for (int o = 0; o < n_box; ++o) {
    if (j_of(o) == ny) continue;
    new_id[std::size_t(o)] = static_cast<int>(x.size());
    const double r = R1 + (R2 - R1) * i_of(o) / nx, theta = 2 * pi * j_of(o) / ny;
    Vec<dim> p = Vec<dim>::Zero();
    p[0] = r * std::cos(theta);
    p[1] = r * std::sin(theta);
    if constexpr (dim == 3) p[2] = H * k_of(o) / n[2];
    x.push_back(p);
  }
  for (int o = 0; o < n_box; ++o)
    if (j_of(o) == ny) new_id[std::size_t(o)] = new_id[std::size_t(o - ny * (nx + 1))];
  auto simplices = box.simplices();
  for (auto& s : simplices)
    for (auto& v : s) v = new_id[std::size_t(v)];
  std::vector<typename Mesh<dim>::Facet> facets;
  std::vector<int> tags;
  for (std::size_t f = 0; f < box.facets().size(); ++f) {
    const std::string& name = box.physical_names().at(box.facet_tags()[f]);
    if (name == "bottom" || name == "top") continue;  // theta = 0 and 2 pi: inside after the merge
    auto facet = box.facets()[f];
    for (auto& v : facet) v = new_id[std::size_t(v)];
    facets.push_back(facet);
    tags.push_back(name == "left" ? 1 : name == "right" ? 2 : name == "back" ? 3 : 4);
  }
  return Mesh<dim>(std::move(x), std::move(simplices), std::move(facets), std::move(tags),
                   {{1, "inner"}, {2, "outer"}, {3, "back"}, {4, "front"}});
}

// The torque per unit length of the fluid on the inner cylinder turning at Omega (the outer at rest).
double couette_torque(double mu, double omega) {
  return -4 * pi * mu * omega * R1 * R1 * R2 * R2 / (R2 * R2 - R1 * R1);
}

Eigen::Vector3d spin3(const Eigen::Matrix<double, 1, 1>& t) { return Eigen::Vector3d(0, 0, t[0]); }
Eigen::Vector3d spin3(const Eigen::Vector3d& t) { return t; }

struct CouetteResult {
  Eigen::Vector3d inner, outer;  // torques about the origin
  double force = 0;              // |force(inner)|
};

template <int dim>
CouetteResult couette(int n_across, bool symmetric) {
  std::array<int, dim> n;
  n[0] = n_across;
  n[1] = 8 * n_across;
  if constexpr (dim == 3) n[2] = 2;
  const auto mesh = annulus<dim>(n);
  Parameters<dim> par;
  par.steady = true;
  par.stokes = true;
  par.symmetric_stress = symmetric;
  Solver<dim> s(mesh, par);
  s.set_velocity("inner", [](const Vec<dim>& x, double) {
    Vec<dim> u = Vec<dim>::Zero();  // Omega = 1 about the z axis
    u[0] = -x[1];
    u[1] = x[0];
    return u;
  });
  s.set_wall("outer");
  if constexpr (dim == 3) s.set_periodic("back", "front", Vec<dim>(0, 0, H));
  s.solve_steady();
  return {spin3(s.torque("inner", Vec<dim>::Zero())), spin3(s.torque("outer", Vec<dim>::Zero())),
          s.force("inner").norm()};
}

}  // namespace

TEST(BoundaryTorque, TaylorCouetteInnerCylinderConvergesToTheStokesTorque2D) {
  const double exact = couette_torque(1.0, 1.0);
  std::vector<double> error, error_outer;
  for (int n : {8, 16, 32}) {
    const CouetteResult r = couette<2>(n, true);
    error.push_back(std::abs(r.inner.z() - exact) / std::abs(exact));
    error_outer.push_back(std::abs(r.outer.z() + exact) / std::abs(exact));
    // the symmetric form's viscous rows have no moment (a rigid rotation has no strain), the pressure rows none at eps
    // = 1: the walls' torques cancel to round-off in the discrete steady state
    EXPECT_LT(std::abs(r.inner.z() + r.outer.z()), 1e-12 * std::abs(exact));
    std::printf(
        "  Taylor-Couette 2D, %d x %d cells: T_inner %.6f, T_outer %.6f (exact -+%.6f), error %.2e, %.2e; "
        "|F_inner| %.1e\n",
        n, 8 * n, r.inner.z(), r.outer.z(), -exact, error.back(), error_outer.back(), r.force);
  }
  const double order = std::log2(error[1] / error[2]), order_outer = std::log2(error_outer[1] / error_outer[2]);
  std::printf("  orders (two finest): inner %.2f, outer %.2f\n", order, order_outer);
  EXPECT_LT(error[2], 1e-3);
  EXPECT_LT(error_outer[2], 1e-3);
  EXPECT_GT(order, 1.8);
  EXPECT_GT(order_outer, 1.8);
}

TEST(BoundaryTorque, TaylorCouetteWithTheLaplacianFormHasThePseudoTractionsMoment2D) {
  // 2 pi R1^2 mu u_theta'(R1), u_theta' = A - B / R1^2
  const double a = -R1 * R1 / (R2 * R2 - R1 * R1), b = R1 * R1 * R2 * R2 / (R2 * R2 - R1 * R1);
  const double pseudo = 2 * pi * R1 * R1 * (a - b / (R1 * R1));
  const CouetteResult r = couette<2>(32, false);
  const double error = std::abs(r.inner.z() - pseudo) / std::abs(pseudo);
  std::printf(
      "  Taylor-Couette 2D, Laplacian form, 32 x 256: T_inner %.6f, pseudo-traction's %.6f (error %.2e), "
      "the stress's %.6f\n",
      r.inner.z(), pseudo, error, couette_torque(1.0, 1.0));
  EXPECT_LT(error, 1e-3);
  // the outer cylinder is at rest: there mu (grad u)^T n vanishes and the pseudo-traction is the stress (docs/fluid.md;
  // review RH4), so its torque is the stress's +4 pi / 3 with this form too, at the symmetric form's tolerance
  const double error_outer = std::abs(r.outer.z() + couette_torque(1.0, 1.0)) / std::abs(couette_torque(1.0, 1.0));
  std::printf("  the outer (at rest): T_outer %.6f, the stress's %.6f (error %.2e)\n", r.outer.z(),
              -couette_torque(1.0, 1.0), error_outer);
  EXPECT_LT(error_outer, 1e-3);
}

TEST(BoundaryTorque, TaylorCouettePeriodicHollowCylinder3D) {
  const double exact = couette_torque(1.0, 1.0) * H;
  const CouetteResult r = couette<3>(16, true);
  const double error = std::abs(r.inner.z() - exact) / std::abs(exact);
  const double error_outer = std::abs(r.outer.z() + exact) / std::abs(exact);
  std::printf(
      "  Taylor-Couette 3D (periodic z), 16 x 128 x 2 cells: T_inner (%.2e, %.2e, %.6f), T_outer z %.6f (exact "
      "-+%.6f), error %.2e, %.2e; |F_inner| %.1e\n",
      r.inner.x(), r.inner.y(), r.inner.z(), r.outer.z(), -exact, error, error_outer, r.force);
  EXPECT_LT(error, 3e-3);
  EXPECT_LT(error_outer, 3e-3);
  EXPECT_LT(r.inner.head<2>().norm(), 1e-10 * std::abs(exact));
}

namespace {

// torque about c' against torque about c - (c' - c) x F: the largest relative mismatch over two names and centres.
template <int dim>
double consistency(const Solver<dim>& s, const std::vector<Vec<dim>>& centres, double* force_arm) {
  double worst = 0;
  *force_arm = 0;
  for (const char* name : {"inner", "outer"}) {
    const Vec<dim> F = s.force(name);
    const Eigen::Vector3d t0 = spin3(s.torque(name, centres[0]));
    for (std::size_t k = 1; k < centres.size(); ++k) {
      const Vec<dim> d = centres[k] - centres[0];
      Eigen::Vector3d d3 = Eigen::Vector3d::Zero(), f3 = Eigen::Vector3d::Zero();
      d3.head<dim>() = d;
      f3.head<dim>() = F;
      const Eigen::Vector3d expected = t0 - d3.cross(f3);
      const Eigen::Vector3d t = spin3(s.torque(name, centres[k]));
      const double scale = t0.norm() + d.norm() * F.norm();
      worst = std::max(worst, (t - expected).norm() / scale);
      *force_arm = std::max(*force_arm, d.norm() * F.norm() / t0.norm());
    }
  }
  return worst;
}

}  // namespace

TEST(BoundaryTorque, TorqueAboutTwoCentresDiffersByTheForcesMoment2DAnd3D) {
  {
    const auto mesh = annulus<2>({4, 32});
    Parameters<2> par;
    par.steady = true;
    par.stokes = true;
    Solver<2> s(mesh, par);
    s.set_velocity("inner", [](const Vec2& x, double) { return Vec2(0.3 - 2.0 * x.y(), 0.1 + 2.0 * x.x()); });
    s.set_wall("outer");
    s.set_porosity([](const Vec2& x) { return 0.6 + 0.3 * x.x() * x.x(); });  // < 1 at the walls
    s.solve_steady();
    double arm = 0;
    const double worst = consistency<2>(s, {Vec2::Zero(), Vec2(0.7, -0.4), Vec2(-3.0, 5.0)}, &arm);
    std::printf(
        "  2D: torque about c' - (torque about c - (c' - c) x F) %.1e of |T| + |c' - c| |F| (|c' - c| |F| up to "
        "%.2g |T|)\n",
        worst, arm);
    EXPECT_GT(arm, 0.1);  // the force's moment counts
    EXPECT_LT(worst, 1e-12);
  }
  {
    const auto mesh = annulus<3>({2, 16, 2});
    Parameters<3> par;
    par.steady = true;
    par.stokes = true;
    par.symmetric_stress = true;
    Solver<3> s(mesh, par);
    const Vec3 axis = Vec3(0.2, -0.3, 1.0), centre(0.1, 0.05, 0.2);
    s.set_velocity("inner", [=](const Vec3& x, double) { return Vec3(Vec3(0.2, 0.0, 0.1) + axis.cross(x - centre)); });
    s.set_wall("outer");
    s.set_wall("back");
    s.set_wall("front");
    s.set_porosity([](const Vec3& x) { return 0.6 + 0.3 * x.x() * x.x() + 0.1 * x.z(); });
    s.solve_steady();
    const Eigen::Vector3d t = s.torque("inner", Vec3::Zero());
    double arm = 0;
    const double worst = consistency<3>(s, {Vec3::Zero(), Vec3(0.7, -0.4, 0.3), Vec3(-3.0, 5.0, 2.0)}, &arm);
    std::printf("  3D: torque (%.4f, %.4f, %.4f); about c' against c %.1e (|c' - c| |F| up to %.2g |T|)\n", t.x(),
                t.y(), t.z(), worst, arm);
    EXPECT_GT(std::abs(t.x()), 1e-2 * t.norm());  // a torque with three components
    EXPECT_GT(std::abs(t.y()), 1e-2 * t.norm());
    EXPECT_GT(arm, 0.1);
    EXPECT_LT(worst, 1e-12);
  }
}

// (c) A node on two boundaries with a velocity condition holds both boundaries' parts of its reaction (review RH4,
//     session 28; docs/fluid.md "Running, output, restart"): the reaction of node i is the residual of its rows, the
//     consistent int t N_i over every facet through i, and at a corner of a wall and a velocity inlet that is the
//     wall's shear share plus the inlet's pressure share, so force("walls") (and torque, the same node forces)
//     holds about p_in h / 2 of the inlet's push per corner, h the inlet's facet length: an O(h) deficit, not
//     round-off. Steady Stokes Poiseuille, L = 1, H = 0.5, mu = 0.1, parabolic inlet U_max = 0.3 (G = 8 mu U_max /
//     H^2 = 0.96, p_in = G L, the walls' force G L H = 0.48 with p_out = 0), structured box 2 ny x ny.
//     Asserted: (i) the deficit converges at first order (both orders in [0.9, 1.3]: the second-order remainder lifts
//     the coarse meshes' order above 1; 2 would be the wall's own discretisation); (ii) the two corners' share
//     p_in h explains it: G L H - p_in h - F_x below a tenth of p_in h at ny = 64 (what is left is second order);
//     (iii) with an open inlet at p_in (its traction imposed, the corner's reaction is the wall's alone) F_x = G L H to
//     1e-12 (Poiseuille.Channel2D checks the profile). Measured (2026-12-16): deficits 7.1e-2, 3.4e-2, 1.6e-2 of G L H
//     at ny = 16, 32, 64 (orders 1.07, 1.05; the Python channel case's 0.446 of 0.48 is its ny = 16); left after
//     p_in h 8.3e-3, 2.4e-3, 6.7e-4; open inlet 5e-15.
TEST(BoundaryForce, AWallNodeSharedWithAVelocityInletHoldsTheInletsPressureShare2D) {
  constexpr double L = 1.0, Hc = 0.5, mu = 0.1, u_max = 0.3;
  const double G = 8 * mu * u_max / (Hc * Hc), p_in = G * L, exact = G * L * Hc;
  auto wall_force = [&](int ny, bool open_inlet) {
    const auto mesh = mesh::structured_box<2>(Vec2::Zero(), Vec2(L, Hc), {2 * ny, ny});
    Parameters<2> par;
    par.viscosity = mu;
    par.steady = true;
    par.stokes = true;
    Solver<2> s(mesh, par);
    s.set_wall("bottom");
    s.set_wall("top");
    if (open_inlet) {
      s.set_open("left", p_in);
      s.set_backflow_stabilisation("left", 0.0);  // the plain traction -p_in n
    } else {
      s.set_velocity("left",
                     [&](const Vec2& x, double) { return Vec2(4 * u_max * x.y() * (Hc - x.y()) / (Hc * Hc), 0); });
    }
    s.set_open("right", 0.0);
    s.solve_steady();
    return s.force("bottom").x() + s.force("top").x();
  };
  std::vector<double> deficit, left;
  for (int ny : {16, 32, 64}) {
    const double F = wall_force(ny, false), h = Hc / ny;
    deficit.push_back((exact - F) / exact);
    left.push_back(std::abs(exact - p_in * h - F) / exact);
    std::printf(
        "  velocity inlet, ny = %d: walls' F_x %.6f of G L H %.3f, deficit %.2e; less the corners' p_in h %.2e\n", ny,
        F, exact, deficit.back(), left.back());
  }
  const double order_coarse = std::log2(deficit[0] / deficit[1]), order_fine = std::log2(deficit[1] / deficit[2]);
  std::printf("  deficit's orders %.2f, %.2f\n", order_coarse, order_fine);
  EXPECT_GT(order_coarse, 0.9);
  EXPECT_LT(order_coarse, 1.3);
  EXPECT_GT(order_fine, 0.9);
  EXPECT_LT(order_fine, 1.3);
  EXPECT_LT(left[2], 0.1 * p_in * (Hc / 64) / exact);
  const double open = wall_force(16, true);
  std::printf("  open inlet at p_in, ny = 16: walls' F_x %.15f (error %.1e)\n", open, std::abs(open - exact) / exact);
  EXPECT_NEAR(open, exact, 1e-12 * exact);
}
