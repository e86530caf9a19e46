// The boundary conditions' setup by name (src/grainflow/fluid/boundary_setup.cpp, docs/fluid.md "Boundary
// conditions"): a velocity of the constant zero on a wall's facet agrees with the wall and runs as the wall alone (a
// nonzero or function velocity there is still refused), through the solver and through a case file; and slip names
// meeting at a node join closest first, so that the normals a node holds do not depend on the order of the names.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "grainflow/core/error.hpp"
#include "grainflow/fluid/boundary_setup.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/simulation.hpp"

using namespace grainflow;
using namespace grainflow::fluid;
using grainflow::mesh::Mesh;

namespace {

constexpr double pi = 3.14159265358979323846;

// The box [0, 2] x [0, 1] (x [0, 1]) of 8 x 4 (x 4) cells with the facets of "left" listed a second time under
// `extra` (as gmsh lists a curve or surface in two physical groups).
template <int dim>
Mesh<dim> box_with_left_twice(const std::string& extra) {
  std::array<int, dim> n;
  n.fill(4);
  n[0] = 8;
  Vec<dim> upper = Vec<dim>::Ones();
  upper[0] = 2;
  const auto box = mesh::structured_box<dim>(Vec<dim>::Zero(), upper, n);
  auto facets = box.facets();
  auto tags = box.facet_tags();
  auto names = box.physical_names();
  const int tag = names.rbegin()->first + 1, left = box.physical_tag("left");
  names[tag] = extra;
  for (std::size_t f = 0; f < box.facets().size(); ++f)
    if (box.facet_tags()[f] == left) facets.push_back(box.facets()[f]), tags.push_back(tag);
  return Mesh<dim>(box.nodes(), box.simplices(), std::move(facets), std::move(tags), std::move(names));
}

struct Cavity {
  std::vector<double> u, p;
  Vec<3> left_force = Vec<3>::Zero(), extra_force = Vec<3>::Zero();
  double max_speed = 0;
};

// Steady Stokes lid-driven cavity (rho = mu = 1): the lid "top" at 1 m/s along x, the other faces no-slip walls, and
// the second name on the left face's facets given `extra_type`: "none" (no condition: the facets are the wall
// "left" only), "wall" or "zero" (the constant velocity 0).
template <int dim>
Cavity cavity(const Mesh<dim>& mesh, const std::string& extra, const std::string& extra_type) {
  Parameters<dim> par;
  par.steady = true;
  par.stokes = true;
  Solver<dim> s(mesh, par);
  s.set_velocity("top", Vec<dim>(Vec<dim>::Unit(0)));
  for (const char* wall : {"bottom", "right", "left"}) s.set_wall(wall);
  if constexpr (dim == 3) {
    s.set_wall("back");
    s.set_wall("front");
  }
  if (extra_type == "wall") s.set_wall(extra);
  if (extra_type == "zero") s.set_velocity(extra, Vec<dim>(Vec<dim>::Zero()));
  s.solve_steady();
  Cavity c;
  c.u = s.velocity();
  c.p = s.pressure();
  for (int k = 0; k < dim; ++k) c.left_force[k] = s.force("left")[k], c.extra_force[k] = s.force(extra)[k];
  for (int i = 0; i < mesh.n_nodes(); ++i) c.max_speed = std::max(c.max_speed, s.velocity_at_node(i).norm());
  return c;
}

template <int dim>
void check_zero_velocity_on_a_walls_facet() {
  // The extra name before and after "left" in the names' order (the first listed keeps a shared facet).
  for (const std::string extra : {"at_rest", "still"}) {
    const auto mesh = box_with_left_twice<dim>(extra);
    const Cavity wall_only = cavity<dim>(mesh, extra, "none");
    EXPECT_GT(wall_only.max_speed, 0.5);  // the lid drives the cavity (its nodes at 1 m/s)
    for (const char* type : {"wall", "zero"}) {
      Cavity c;
      ASSERT_NO_THROW(c = cavity<dim>(mesh, extra, type)) << extra << ", " << type;
      // Bit for bit: every node of the shared facets is held at u = 0 either way, with the same rows.
      EXPECT_EQ(c.u, wall_only.u) << extra << ", " << type;
      EXPECT_EQ(c.p, wall_only.p) << extra << ", " << type;
      EXPECT_EQ(c.left_force, wall_only.left_force) << extra << ", " << type;
      // force(name) sums the reactions of the name's nodes: each of the two names holds the shared facets' whole
      // reaction (here the same nodes: the same force, bit for bit), as two walls on one facet do (RH3).
      EXPECT_EQ(c.extra_force, c.left_force) << extra << ", " << type;
      EXPECT_GT(c.left_force.norm(), 0.0);
    }
  }
}

}  // namespace

// A velocity of the constant zero and a no-slip wall named on one facet (a gmsh curve or surface in two groups) agree:
// u = 0 at the facet's nodes whichever wins there. Before 2026-12-16 setup() refused it as it refuses any velocity on
// a wall's facet (a function of position and time cannot be compared); now it runs, and equals the run where the
// facets are the wall alone, bit for bit (velocity, pressure and the wall's force), as two walls do. Without the
// change: refused ("the velocity boundary ... and the wall boundary ...").
TEST(BoundarySetup, AZeroVelocityOnAWallsFacetRunsAsTheWallAlone2D) { check_zero_velocity_on_a_walls_facet<2>(); }

TEST(BoundarySetup, AZeroVelocityOnAWallsFacetRunsAsTheWallAlone3D) { check_zero_velocity_on_a_walls_facet<3>(); }

// Only the constant zero is taken as agreeing: a nonzero constant (1 mm/s), a function that returns zero (not
// compared), and a zero velocity beside a nonzero one on one facet are still refused, naming both boundaries; two
// velocities of the constant zero on one facet agree (accepted).
TEST(BoundarySetup, ANonZeroOrFunctionVelocityOnAWallsFacetIsStillRefused) {
  const auto mesh = box_with_left_twice<2>("still");
  const auto refusal = [&](auto set_still, const char* left) {
    Parameters<2> par;
    par.steady = true;
    par.stokes = true;
    Solver<2> s(mesh, par);
    s.set_velocity("top", Vec<2>(1, 0));
    s.set_wall("bottom");
    s.set_wall("right");
    if (std::string(left) == "nonzero") {
      s.set_velocity("left", Vec<2>(0, 1e-3));
    } else if (std::string(left) == "zero") {
      s.set_velocity("left", Vec<2>(0, 0));
    } else {
      s.set_wall("left");
    }
    set_still(s);
    try {
      s.solve_steady();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string nonzero = refusal([](Solver<2>& s) { s.set_velocity("still", Vec<2>(1e-3, 0)); }, "wall");
  EXPECT_NE(nonzero.find("the velocity boundary \"still\" and the wall boundary \"left\" share 4 facets"),
            std::string::npos)
      << nonzero;
  EXPECT_NE(nonzero.find("only a velocity of the constant zero agrees with a wall"), std::string::npos) << nonzero;
  const std::string function = refusal(
      [](Solver<2>& s) { s.set_velocity("still", [](const Vec<2>&, double) { return Vec<2>(0, 0); }); }, "wall");
  EXPECT_NE(function.find("the velocity boundary \"still\" and the wall boundary \"left\""), std::string::npos)
      << function;
  const std::string beside_nonzero = refusal([](Solver<2>& s) { s.set_velocity("still", Vec<2>(0, 0)); }, "nonzero");
  EXPECT_NE(beside_nonzero.find("the velocity boundary \"left\" and the velocity boundary \"still\""),
            std::string::npos)
      << beside_nonzero;
  EXPECT_EQ(refusal([](Solver<2>& s) { s.set_velocity("still", Vec<2>(0, 0)); }, "wall"), "");  // the zero: accepted
  EXPECT_EQ(refusal([](Solver<2>& s) { s.set_velocity("still", Vec<2>(0, 0)); }, "zero"), "");  // two zeros too
}

namespace {

namespace fs = std::filesystem;

std::string scratch(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("grainflow-boundary-setup-tests-" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A lid-driven unit square of water-like fluid (rho = 1, mu = 0.01, two steps of 0.1 s) meshed by gmsh (h = 1/8): the
// lid "lid" at 1 m/s, the group "walls" over the other three sides left without a condition (a no-slip wall), and
// the group "left" over the left side a second time, given `left` (a [[fluid.boundaries]] entry's keys; empty: none).
// Runs it into `dir` and returns the error, "" when it ran.
std::string run_square(const std::string& name, const std::string& left, const std::string& dir) {
  const std::string folder = scratch(name + "-case");
  std::ofstream(folder + "/square.geo")
      << "h = 0.125;\nPoint(1) = {0, 0, 0, h}; Point(2) = {1, 0, 0, h}; Point(3) = {1, 1, 0, h}; Point(4) = {0, 1, 0, "
         "h};\nLine(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};\nCurve Loop(1) = {1, 2, 3, "
         "4};\nPlane Surface(1) = {1};\nPhysical Curve(\"lid\") = {3};\nPhysical Curve(\"walls\") = {1, 2, 4};\n"
         "Physical Curve(\"left\") = {4};\nPhysical Surface(\"fluid\") = {1};\n";
  std::ofstream(folder + "/case.toml")
      << "dim = 2\ngravity = [0.0, 0.0]\n[time]\ndt = 0.1\nend = 0.2\n[output]\ninterval = 0.2\n"
         "checkpoint_interval = 0.2\n[fluid]\nmesh = \"square.geo\"\ndensity = 1.0\nviscosity = 0.01\n"
         "[[fluid.boundaries]]\nname = \"lid\"\ntype = \"velocity\"\nvelocity = [1.0, 0.0]\n"
      << (left.empty() ? "" : "[[fluid.boundaries]]\nname = \"left\"\n" + left);
  try {
    sim::RunSettings settings;
    settings.output_dir = dir;
    settings.quiet = true;
    sim::run_case(sim::load_case(folder + "/case.toml"), settings);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Through a case file: `velocity = [0, 0]` (numbers, or expressions of neither x nor t that give 0) is the constant
// zero and runs on the facets of a wall group (the unlisted "walls"), writing the checkpoint and fields of the case
// where "left" is a wall (bit for bit); a nonzero number or an expression of x or t (0*t, x - x: zero but a
// function) is still refused. Without the change the zero was refused too (every case-file velocity was a function).
TEST(BoundarySetup, AZeroVelocityInACaseFileOnAWallGroupsFacetsRuns) {
  const std::string wall = scratch("wall"), zero = scratch("zero"), expression = scratch("zero-expression");
  ASSERT_EQ(run_square("wall", "type = \"wall\"\n", wall), "");
  ASSERT_EQ(run_square("zero", "type = \"velocity\"\nvelocity = [0, 0.0]\n", zero), "");
  ASSERT_EQ(run_square("zero-expression", "type = \"velocity\"\nvelocity = [\"0\", \"1 - 1\"]\n", expression), "");
  const std::string checkpoint = slurp(wall + "/checkpoint.bin");
  EXPECT_GT(checkpoint.size(), 100u);
  EXPECT_EQ(slurp(zero + "/checkpoint.bin"), checkpoint);
  EXPECT_EQ(slurp(expression + "/checkpoint.bin"), checkpoint);
  EXPECT_EQ(slurp(zero + "/fluid_000001.vtu"), slurp(wall + "/fluid_000001.vtu"));
  // "x - x" gives 0 but names x: a function by name, refused as "0*t" is (docs/fluid.md; RH3).
  for (const char* velocity : {"[0, 0.001]", "[\"0*t\", 0]", "[\"x - x\", 0]"}) {
    const std::string e =
        run_square("refused", std::string("type = \"velocity\"\nvelocity = ") + velocity + "\n", scratch("refused"));
    EXPECT_NE(e.find("the velocity boundary \"left\" and the wall boundary \"walls\" share 8 facets"),
              std::string::npos)
        << velocity << ": " << e;
  }
}

namespace {

Vec<3> tilted(double degrees, double azimuth) {  // the unit vector `degrees` off +z towards the azimuth
  const double t = degrees * pi / 180, a = azimuth * pi / 180;
  return {std::sin(t) * std::cos(a), std::sin(t) * std::sin(a), std::cos(t)};
}

double degrees_between(const Vec<3>& a, const Vec<3>& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / pi;
}

// Three slip normals at a node: B (+z) within 17.5 degrees of A (17 degrees off B, azimuth 0) and of C (15.5
// degrees, azimuth 110), nearer C; A and C 26.5 degrees apart. The nearer pair is B and C; B + C stays 21 degrees off
// A, A + B would stay 20.2 degrees off C (both beyond the bound: two sums either way, different ones).
const Vec<3> normal_a = tilted(17, 0), normal_b = tilted(0, 0), normal_c = tilted(15.5, 110);

// A fan of six tetrahedra round the apex (0, 0, 0) on the bottom node (0, 0, -1): ring node j at azimuth 60 j,
// radius 1, on the plane through the apex of normal A (j = 0, 1), B (2, 3) or C (4, 5). The top faces (apex, ring j,
// ring j + 1) of j = 0, 2, 4 lie in those planes and are named names[0], names[1], names[2]; the other faces are
// "rest". `planes` replaces A, B, C.
Mesh<3> fan(const std::array<std::string, 3>& names,
            const std::array<Vec<3>, 3>& planes = {normal_a, normal_b, normal_c}) {
  std::vector<Vec<3>> x = {Vec<3>::Zero()};
  for (int j = 0; j < 6; ++j) {
    const Vec<3>& n = planes[static_cast<std::size_t>(j / 2)];
    const double c = std::cos(pi * j / 3), s = std::sin(pi * j / 3);
    x.push_back({c, s, -(n[0] * c + n[1] * s) / n[2]});
  }
  x.push_back({0, 0, -1});
  std::vector<std::array<int, 4>> simplices;
  std::vector<std::array<int, 3>> facets;
  std::vector<int> tags;
  for (int j = 0; j < 6; ++j) {
    const int a = 1 + j, b = 1 + (j + 1) % 6;
    simplices.push_back({0, a, b, 7});
    facets.push_back({0, a, b});
    tags.push_back(j % 2 == 0 ? 1 + j / 2 : 4);
    facets.push_back({a, b, 7});
    tags.push_back(4);
  }
  std::map<int, std::string> physical = {{1, names[0]}, {2, names[1]}, {3, names[2]}, {4, "rest"}};
  return Mesh<3>(x, simplices, facets, tags, physical);
}

}  // namespace

// merge_slip_normals on its own: the three groups above, one per name, in each of the 6 orders of the names. The node
// holds two sums, A alone and B + C (the nearest pair), whatever the order: sum B + C to round-off (1e-15 relative:
// two unit vectors added in either order). Measured: every order A and B + C. Before 2026-12-16 (a group joining the
// first sum held within 17.5 degrees, a grown sum then the first other within it) the 3 orders where A's name comes
// before C's held A + B and C: B joined, or was joined by, whichever of A and C came first, not the nearer.
TEST(BoundarySetup, ANameBetweenTwoOthersJoinsTheNearerInAnyOrder) {
  EXPECT_LT(degrees_between(normal_a, normal_b), 17.5);
  EXPECT_LT(degrees_between(normal_c, normal_b), degrees_between(normal_a, normal_b));
  EXPECT_GT(degrees_between(normal_a, normal_c), 17.5);
  EXPECT_GT(degrees_between(normal_a, normal_b + normal_c), 17.5);
  EXPECT_GT(degrees_between(normal_a + normal_b, normal_c), 17.5);
  std::array<int, 3> order = {0, 1, 2};  // order[k]: the name (its position in the names' order) of group k (A, B, C)
  int orders = 0;
  do {
    std::vector<detail::HeldNormal<3>> groups(3);
    const std::array<Vec<3>, 3> normals = {normal_a, normal_b, normal_c};
    for (int g = 0; g < 3; ++g) groups[static_cast<std::size_t>(order[g])] = {normals[g], {order[g]}};
    const auto held = detail::merge_slip_normals<3>(groups);
    ASSERT_EQ(held.size(), 2u);
    for (const auto& h : held) {
      auto names = h.names;
      std::sort(names.begin(), names.end());
      if (names.size() == 1) {
        EXPECT_EQ(names[0], order[0]) << "A alone, order " << order[0] << order[1] << order[2];
        EXPECT_EQ(h.sum, normal_a);
      } else {
        std::vector<int> bc = {order[1], order[2]};
        std::sort(bc.begin(), bc.end());
        EXPECT_EQ(names, bc) << "B with C, order " << order[0] << order[1] << order[2];
        EXPECT_LT((h.sum - (normal_b + normal_c)).norm(), 1e-15 * (normal_b + normal_c).norm());
      }
    }
    ++orders;
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(orders, 6);
}

// The same through the solver: the fan's apex, on the three slip names A, B, C, holds two normals (a 3D node: u along
// one tangent t), and t must be the same line whatever the names are called (their order is the names'): t along
// A x (B + C) (area-weighted facet normals), |t . that| within 1e-12 of 1 (round-off of the normalisations). Measured:
// every order 0.000 degrees off. With the first-match merge (before 2026-12-16), the names a b c, a c b and b a c for
// A B C (A's before C's) held A + B and C instead: t 26.0 degrees off, so renaming the faces moved the direction the
// fluid may slide along at the node.
TEST(BoundarySetup, ANameBetweenTwoOthersJoinsTheNearerInAnyOrder3DMesh) {
  std::array<std::string, 3> names = {"a", "b", "c"};
  int orders = 0;
  do {
    const Mesh<3> mesh = fan(names);
    Solver<3> s(mesh, Parameters<3>{});
    for (const auto& n : names) s.set_slip(n);
    s.setup();
    std::array<Vec<3>, 3> area_normals;  // A, B, C: area-weighted, as the merge sums them
    for (int k = 0; k < 3; ++k) {
      const int f = mesh.facets_of(names[static_cast<std::size_t>(k)])[0];
      double area;
      area_normals[static_cast<std::size_t>(k)] = mesh.facet_normal(f, &area);
      area_normals[static_cast<std::size_t>(k)] *= area;
    }
    const Vec<3> expected = area_normals[0].cross(area_normals[1] + area_normals[2]).normalized();
    Eigen::Matrix3d frame;
    ASSERT_EQ(s.velocity_constraint(0, frame), 2) << names[0] << names[1] << names[2];
    const double alignment = std::abs(frame.col(2).dot(expected));
    std::printf("  names %s %s %s for A B C: tangent %.3f degrees off A x (B + C)\n", names[0].c_str(),
                names[1].c_str(), names[2].c_str(), std::acos(std::min(1.0, alignment)) * 180 / pi);
    EXPECT_GT(alignment, 1 - 1e-12) << names[0] << names[1] << names[2];
    ++orders;
  } while (std::next_permutation(names.begin(), names.end()));
  EXPECT_EQ(orders, 6);
}

// Three slip faces at a 3D node that stay apart (pairwise beyond 17.5 degrees, so no merge) but lie near one plane:
// the node holds two normals, and which two must not depend on the order of the names. The pair furthest apart is
// held (the best-conditioned span; the third lies within 0.3 of it), so u slides along X x Z in every order. (1) H3's
// case (RH3, session 28): X 20 degrees off +z at azimuth 0, Y = +z, Z 20 degrees off at azimuth 210 (XY 20, YZ 20,
// XZ 38.6 degrees). Before (Gram-Schmidt in the order of the names, the last one dropped): the tangent along
// X x Y, Y x Z or X x Z by order, 15 and 30 degrees apart. (2) Z 25 degrees off at azimuth 240: before, the two
// orders that took X and Y first also held Z (three normals, u = 0 at the node), the other four two normals. The
// apex's tangent within 1e-12 of X x Z (round-off of the normalisations), its normals two, in all 6 orders.
TEST(BoundarySetup, ThreeSlipFacesNearOnePlaneHoldTheSameTwoNormalsInAnyOrder3DMesh) {
  for (const auto& [z_tilt, z_azimuth] : {std::pair{20.0, 210.0}, std::pair{25.0, 240.0}}) {
    const std::array<Vec<3>, 3> planes = {tilted(20, 0), tilted(0, 0), tilted(z_tilt, z_azimuth)};
    std::array<std::string, 3> names = {"x", "y", "z"};
    int orders = 0;
    do {
      const Mesh<3> mesh = fan(names, planes);
      Solver<3> s(mesh, Parameters<3>{});
      for (const auto& n : names) s.set_slip(n);
      s.setup();
      const Vec<3> expected = planes[0].cross(planes[2]).normalized();
      Eigen::Matrix3d frame;
      ASSERT_EQ(s.velocity_constraint(0, frame), 2) << z_tilt << ": " << names[0] << names[1] << names[2];
      const double alignment = std::abs(frame.col(2).dot(expected));
      std::printf("  Z %.0f degrees off: names %s %s %s for X Y Z: tangent %.3f degrees off X x Z\n", z_tilt,
                  names[0].c_str(), names[1].c_str(), names[2].c_str(), std::acos(std::min(1.0, alignment)) * 180 / pi);
      EXPECT_GT(alignment, 1 - 1e-12) << z_tilt << ": " << names[0] << names[1] << names[2];
      ++orders;
    } while (std::next_permutation(names.begin(), names.end()));
    EXPECT_EQ(orders, 6);
  }
}
