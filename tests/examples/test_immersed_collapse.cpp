// examples/immersed-collapse-3d, shortened (ctest -L long): a column of about 1100 spheres (d = 2 mm,
// glass) in a slab 6 d thick collapses in a viscous liquid (0.3 Pa s, St = 0.07) after its gate lifts,
// once from a loose packing (poured at mu = 1: solid fraction 0.571 in the slab's core) and once from a
// dense one (poured frictionless: 0.618), both run at mu = 0.5. Rondon, Pouliquen & Aussillous 2011
// (Phys. Fluids 23, 073301; their abstract is the part of the paper read for this work): "loose
// packings give rise to thin and long deposits, the dynamics being fast. A positive liquid pressure is
// measured below the column. For dense packings, the runout distance is twice less, the flow is slow,
// and a negative pore pressure is measured during the flow". Criteria fixed from it (as for the 2D
// example, test_examples.cpp):
//  (1) dense runout / loose runout in [0.3, 0.7] ("twice less");
//  (2) the excess pore pressure p - rho_f g (H - z), averaged over the mesh nodes under the column
//      (x <= W, z <= 6 mm) and over the outputs of the first 0.2 s after the gate starts to lift, is
//      positive for the loose column and negative for the dense one, each beyond the larger of the two
//      columns' rest-state means (outputs at 0.04 s <= t < 0.1 s, before the lift);
//  (3) the dense flow is slower.
// Measured on the full runs (examples/immersed-collapse-3d/README.md, tree of 2026-12-13 23:00 UTC):
// (1) not met: 0.93 at 8 s and 0.96 at 16 s, the dense deposit still creeping faster than the loose
// one; (2) dense -37.2 Pa, met; loose -15.8 Pa, not met (the wrong sign), against rest-state means of
// +11.6 / -0.5 Pa (loose / dense); (3) met early: fronts at 1 s 6.4 (loose) and 3.3 mm (dense). The 3D model, like the
// 2D one, does not reproduce (1) nor the loose half of (2): the loose packing dilates when it fails,
// as the dense one does, only less (README, "Why the loose column does not contract"; measured since:
// the loose pour is at the model's critical state, not below it, README "Why the factor two is not
// reproduced: measured"); this test
// checks what it does reproduce, on runs shortened to 1 s: the dense half of (2) and (3) read at a
// fixed time, and that the dense column dilates where it fails (the mechanism Rondon et al. give for
// its negative pore pressure). 24 s of CPU for the two runs (one thread, 2026-12-13 23:25 UTC, load 9:
// 139 s wall).
// The second test (CriticalState3d, below) measures the critical state of the same spheres in a shear cell.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "example_support.hpp"

using namespace grainflow;
using namespace grainflow::examples;

namespace {
constexpr double g = 9.81, W = 0.03, T = 0.012, tank = 0.06, rho_f = 1000, lift = 0.1;

// Solid fraction of the box [lo, hi] covered by the spheres of f, sampled on an n^3 grid.
double solid_fraction(const Frame& f, const Vec3& lo, const Vec3& hi, int n = 30) {
  long covered = 0, total = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Vec3 p(lo.x() + (hi.x() - lo.x()) * (i + 0.5) / n, lo.y() + (hi.y() - lo.y()) * (j + 0.5) / n,
                     lo.z() + (hi.z() - lo.z()) * (k + 0.5) / n);
        ++total;
        for (std::size_t s = 0; s < f.size(); ++s)
          if ((p - f.x[s]).squaredNorm() < f.r[s] * f.r[s]) {
            ++covered;
            break;
          }
      }
  return double(covered) / double(total);
}

struct Collapse3d {
  std::vector<double> t, front, excess;
  double rest_excess = 0, early_excess = 0;
  double core_start = 0;                // solid fraction of the column's core at the lift
  double face_start = 0, face_end = 0;  // of the half next to the gate, at the lift and at the end
};

Collapse3d run_collapse(const std::string& packing, double end) {
  const std::string dir = run_collapse_column("immersed-collapse-3d", packing, end);

  const auto grains = read_frames(dir);
  const std::string pvd = dir + "/fluid.pvd";
  const auto fluid = io::read_pvd(pvd);
  EXPECT_EQ(grains.size(), fluid.size());
  Collapse3d c;
  double rest = 0, early = 0;
  int n_rest = 0, n_early = 0;
  for (std::size_t k = 0; k < std::min(grains.size(), fluid.size()); ++k) {
    const Frame& f = grains[k];
    c.t.push_back(f.time);
    c.front.push_back(deposit_front(f, W, 2e-3).x);  // gap: one mean diameter
    const io::VtkUnstructuredGrid grid = io::read_vtu(io::resolve_pvd_file(pvd, fluid[k]));
    const auto& p = grid.point_data.get("pressure").float64;
    double s = 0;
    int n = 0;
    for (std::size_t i = 0; i < grid.points.size(); ++i) {
      const Vec3 x = grid.points[i];
      if (x.x() <= W + 1e-9 && x.z() <= 0.006 + 1e-9) s += p[i] - rho_f * g * (tank - x.z()), ++n;
    }
    c.excess.push_back(s / n);
    if (f.time >= 0.04 - 1e-9 && f.time < lift - 1e-9) rest += c.excess.back(), ++n_rest;
    if (f.time >= lift - 1e-9 && f.time <= lift + 0.2 + 1e-9) early += c.excess.back(), ++n_early;
    if (std::abs(f.time - lift) < 1e-9) {
      c.core_start = solid_fraction(f, Vec3(0.003, 0.002, 0.003), Vec3(W - 0.003, T - 0.002, 0.021));
      c.face_start = solid_fraction(f, Vec3(0.015, 0.002, 0.003), Vec3(W - 0.003, T - 0.002, 0.015));
    }
  }
  c.face_end = solid_fraction(grains.back(), Vec3(0.015, 0.002, 0.003), Vec3(W - 0.003, T - 0.002, 0.015));
  c.rest_excess = rest / n_rest;
  c.early_excess = early / n_early;
  std::printf(
      "[immersed collapse 3D %s, %.1f s] core solid fraction %.3f; excess pore pressure under the column: at rest "
      "%.1f Pa, first 0.2 s of the collapse %.1f Pa; front advance %.1f mm; solid fraction by the gate %.3f -> "
      "%.3f\n",
      packing.c_str(), end, c.core_start, c.rest_excess, c.early_excess, 1e3 * (c.front.back() - W), c.face_start,
      c.face_end);
  return c;
}
}  // namespace

TEST(ImmersedCollapse3dExample, DenseColumnDilatesSucksLiquidInAndFlowsSlowerThanTheLooseOne) {
  const Collapse3d loose = run_collapse("loose", 1.0), dense = run_collapse("dense", 1.0);
  // The packings are the experiment's (Rondon et al.: loose 0.55, dense 0.60, as the task quotes
  // them; the frictional spheres' critical state lies between, about 0.58; measured for these spheres
  // in a sheared cell, examples/immersed-collapse-3d/critical_state.py: 0.58-0.585, 0.56 within 1.5 d
  // of a rough moving wall, so the loose pour is at it rather than below): checked on the slab's core
  // (one diameter from its faces, 3 mm from the walls, floor and top; on this test's 30^3 grid), measured
  // 0.576 and 0.625 (0.571 and 0.618 on make_packings.py's finer grid).
  ASSERT_LT(loose.core_start, 0.58);
  ASSERT_GT(dense.core_start, 0.60);
  const double noise = std::max(std::abs(loose.rest_excess), std::abs(dense.rest_excess));
  // (2), dense half: negative pore pressure in the first moments, beyond the rest-state offset
  // (measured -37.2 against 11.6 Pa).
  EXPECT_LT(dense.early_excess, -noise);
  // The mechanism: the dense packing dilates where it fails. The solid fraction of the half by the
  // gate (a fixed box, so grains leaving it count too) falls by more than 0.01 and by more than the
  // loose column's does (measured 0.620 -> 0.601 against
  // 0.567 -> 0.561 by 1 s).
  EXPECT_GT(dense.face_start - dense.face_end, 0.01);
  EXPECT_GT(dense.face_start - dense.face_end, loose.face_start - loose.face_end);
  // (3): the dense column's front has advanced less by t = 1 s (measured 3.3 against 6.4 mm), by more
  // than the 3-9 % a collapse's front moves between builds (examples/column-collapse-2d/README.md):
  // at most 0.8 of the loose one's advance.
  EXPECT_LT(dense.front.back() - W, 0.8 * (loose.front.back() - W));
  EXPECT_GT(dense.front.back(), W + 1e-3);  // but it did flow
}

namespace {
// The solid fraction covered by the spheres of f in the rings 8.5 mm <= r < 11 mm and 11 mm <= r < 13.5 mm
// about the shear cell's axis, 2 mm < z < 9 mm (below its surface everywhere), sampled on a 0.25 mm grid;
// examples/immersed-collapse-3d/critical_state.py measures the same rings on a 0.2 mm grid.
struct Rings {
  double inner = 0, middle = 0;
};

Rings ring_fractions(const Frame& f) {
  constexpr double h = 0.25e-3, R = 0.0135, z0 = 0.002, z1 = 0.009, r_in = 0.0085, r_mid = 0.011;
  const int n = int(std::ceil(2 * R / h)), nz = int(std::ceil((z1 - z0) / h));
  std::vector<char> hit(std::size_t(n) * n * nz, 0);
  const auto cell = [&](double v, double lo, int m) { return std::clamp(int(std::floor((v - lo) / h)), 0, m - 1); };
  for (std::size_t s = 0; s < f.size(); ++s) {
    const Vec3& c = f.x[s];
    const double r = f.r[s];
    if (c.z() + r < z0 || c.z() - r > z1) continue;
    for (int i = cell(c.x() - r, -R, n); i <= cell(c.x() + r, -R, n); ++i)
      for (int j = cell(c.y() - r, -R, n); j <= cell(c.y() + r, -R, n); ++j)
        for (int k = cell(c.z() - r, z0, nz); k <= cell(c.z() + r, z0, nz); ++k) {
          const Vec3 p(-R + (i + 0.5) * h, -R + (j + 0.5) * h, z0 + (k + 0.5) * h);
          if ((p - c).squaredNorm() < r * r) hit[(std::size_t(i) * n + j) * nz + k] = 1;
        }
  }
  long covered[2] = {0, 0}, total[2] = {0, 0};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double rho = std::hypot(-R + (i + 0.5) * h, -R + (j + 0.5) * h);
      const int ring = rho >= r_in && rho < r_mid ? 0 : rho >= r_mid && rho < R ? 1 : -1;
      if (ring < 0) continue;
      for (int k = 0; k < nz; ++k) covered[ring] += hit[(std::size_t(i) * n + j) * nz + k], ++total[ring];
    }
  return {double(covered[0]) / double(total[0]), double(covered[1]) / double(total[1])};
}

std::vector<Frame> run_shear_cell(const std::vector<std::string>& overrides, const std::string& tag) {
  const fs::path dir = scratch_root() / ("shear-cell-" + tag);
  fs::remove_all(dir);
  sim::Case c = sim::load_case(source_dir() + "/examples/immersed-collapse-3d/shear-cell.toml", overrides);
  sim::RunSettings s;
  s.output_dir = dir.string();
  s.quiet = true;
  sim::run_case(c, s);
  return read_frames(dir.string());
}
}  // namespace

// The critical state of the example's spheres (examples/immersed-collapse-3d/README.md, "Why the factor
// two is not reproduced: measured"), shortened: the annular shear cell of critical_state.py (1350 spheres,
// mu = 0.5, a rough inner cylinder turning at 1.25 rad/s, the grains' weight confining them at 0-170 Pa,
// dry) sheared 0.35 s from the dense pour (poured frictionless, as dense.csv). A packing denser than the
// critical state dilates when sheared, down to the critical fraction (the critical-state concept: Schofield
// & Wroth 1968; for frictional spheres at mu = 0.5 about 0.58-0.59, as the README recalls it); the loose
// pour (poured at mu = 1, as loose.csv) is at it: sheared 2 s it keeps its fraction in these rings (0.562
// -> 0.560 and 0.581 -> 0.585, full run in the README; not rerun here, where only the dense pour is
// sheared and compared with the loose pour as poured), so the dense pour must end at the loose pour's
// fraction. Tolerance 0.015: three times the rings' fluctuation in steady shear (standard deviation
// 0.004-0.006 over 1-2.3 s, README). Measured here (0.25 mm grid; 2026-12-14 02:35 UTC): the loose pour
// 0.561 (inner ring) and 0.578 (next ring), the dense pour 0.630 -> 0.555 and 0.629 -> 0.585. 51 s of CPU
// (one thread, 138 s wall at load 16).
TEST(CriticalState3d, ShearedDensePourDilatesToTheLoosePoursSolidFraction) {
  const Rings loose =
      ring_fractions(run_shear_cell({"grains[0].file=cell-loose.csv", "time.end=0.001"}, "loose").front());
  const auto dense = run_shear_cell({}, "dense");
  const Rings start = ring_fractions(dense.front()), end = ring_fractions(dense.back());
  std::printf(
      "[shear cell] solid fraction, ring by the turning cylinder / next ring: loose pour %.4f / %.4f; dense "
      "pour %.4f / %.4f -> %.4f / %.4f after %.2f s of shear\n",
      loose.inner, loose.middle, start.inner, start.middle, end.inner, end.middle, dense.back().time - 0.05);
  ASSERT_NEAR(dense.back().time, 0.4, 1e-9);
  // The dense pour starts well above the loose one (0.63 against 0.56-0.58) and dilates.
  EXPECT_GT(start.inner - loose.inner, 0.04);
  EXPECT_GT(start.middle - loose.middle, 0.03);
  EXPECT_GT(start.inner - end.inner, 0.04);
  EXPECT_GT(start.middle - end.middle, 0.03);
  // It ends at the loose pour's fraction: the loose pour is at the critical state, not below it.
  EXPECT_NEAR(end.inner, loose.inner, 0.015);
  EXPECT_NEAR(end.middle, loose.middle, 0.015);
}
