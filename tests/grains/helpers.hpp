#pragma once
// Small builders shared by the grains tests.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "grainflow/core/error.hpp"
#include "grainflow/grains/generation.hpp"
#include "grainflow/grains/grain_system.hpp"

namespace grainflow::grains::test {

// A horizontal floor y = 0 (2D segment) or z = 0 (3D: two triangles) spanning [-half, half].
inline int add_floor(GrainSystem<2>& s, double half = 1.0) {
  const int tag = s.boundaries.add_tag("floor");
  s.boundaries.add_mesh({Vec2(-half, 0), Vec2(half, 0)}, {{0, 1}}, {tag});
  return tag;
}
inline int add_floor(GrainSystem<3>& s, double half = 1.0) {
  const int tag = s.boundaries.add_tag("floor");
  s.boundaries.add_mesh({Vec3(-half, -half, 0), Vec3(half, -half, 0), Vec3(half, half, 0), Vec3(-half, half, 0)},
                        {{0, 1, 2}, {0, 2, 3}}, {tag, tag});
  return tag;
}

template <int dim>
typename Dim<dim>::Vec up(double h) {
  typename Dim<dim>::Vec x = Dim<dim>::Vec::Zero();
  x[dim - 1] = h;
  return x;
}

// Vertical side walls of a box [-half, half]^(dim-1) x [0, height] (2D: two segments; 3D: four
// faces of two triangles each), tagged `walls`.
inline void add_side_walls(GrainSystem<2>& s, double half, double height, int walls) {
  s.boundaries.add_mesh({Vec2(-half, 0), Vec2(-half, height), Vec2(half, 0), Vec2(half, height)}, {{0, 1}, {2, 3}},
                        {walls, walls});
}
inline void add_side_walls(GrainSystem<3>& s, double half, double height, int walls) {
  std::vector<Vec3> pts;
  std::vector<std::array<int, 3>> tris;
  const double c[4][2] = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};
  for (int k = 0; k < 4; ++k) {
    const auto& a = c[k];
    const auto& b = c[(k + 1) % 4];
    const int base = static_cast<int>(pts.size());
    pts.insert(pts.end(),
               {Vec3(a[0], a[1], 0), Vec3(b[0], b[1], 0), Vec3(b[0], b[1], height), Vec3(a[0], a[1], height)});
    tris.push_back({base, base + 1, base + 2});
    tris.push_back({base, base + 2, base + 3});
  }
  s.boundaries.add_mesh(pts, tris, std::vector<int>(tris.size(), walls));
}

// The pile of the solver tests: grains of radius 0.8-1 r (friction 0.3) on a lattice up to 25 r in a
// walled column of half-width 1.05 per_side r (frictionless walls: material 1), on a floor, under
// gravity g; 12 grains a side in 2D, 5 in 3D. Returns the floor's tag.
template <int dim>
int build_walled_pile(GrainSystem<dim>& s, double r, double g) {
  using Vec = typename Dim<dim>::Vec;
  const int per_side = dim == 2 ? 12 : 5;
  const double half = per_side * r * 1.05;
  s.set_n_materials(2);
  s.set_friction(0, 0, 0.3);
  s.set_friction(0, 1, 0.0);
  s.gravity = up<dim>(-g);
  const int floor = add_floor(s, half);
  add_side_walls(s, half, 30 * r, s.boundaries.add_tag("walls", 1));
  Vec lo = Vec::Constant(-half + 0.01 * r), hi = Vec::Constant(half - 0.01 * r);
  lo[dim - 1] = 0.01 * r;
  hi[dim - 1] = 25 * r;
  fill_lattice(s, lo, hi, RadiusDistribution::uniform(0.8 * r, r), 2500, 0, 5, dim == 2 ? 120 : 100, 0.05, 0.05);
  return floor;
}

// The agitated closed box of the energy tests (ImpactTest.KineticEnergyNeverIncreasesInClosedBox):
// grains of radius 3-5 mm (friction 0.3) on a lattice with random velocities, no gravity.
template <int dim>
void fill_agitated_box(GrainSystem<dim>& s) {
  using Vec = typename Dim<dim>::Vec;
  s.set_friction(0, 0, 0.3);
  const int box = s.boundaries.add_tag("box");
  s.boundaries.add_box(Vec::Zero(), Vec::Constant(dim == 2 ? 0.2 : 0.08), box);
  fill_lattice(s, Vec::Constant(0.001), Vec::Constant(dim == 2 ? 0.199 : 0.079),
               RadiusDistribution::uniform(0.003, 0.005), 2500, 0, 7, dim == 2 ? 600 : 400, 0.05, 1.0);
}

// The energy check of a closed system without driving: 150 steps of 2 ms, the kinetic energy never
// increases by more than the energy the solver may inject by pushing overlaps <= tol apart, bounded
// by 1e-9 of the initial energy (measured much smaller), and it does dissipate (below 0.9 of the
// initial: the check could not pass with contacts off).
template <int dim>
void expect_kinetic_energy_never_increases(GrainSystem<dim>& s) {
  double e = s.kinetic_energy();
  const double e0 = e;
  for (int k = 0; k < 150; ++k) {
    const StepReport rep = s.step(2e-3);
    ASSERT_TRUE(rep.converged);
    const double e1 = s.kinetic_energy();
    ASSERT_LE(e1, e + 1e-9 * e0) << "step " << k;
    e = e1;
  }
  EXPECT_LT(e, 0.9 * e0);
}

// The message of the grainflow::Error that f throws ("" if none).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace grainflow::grains::test
