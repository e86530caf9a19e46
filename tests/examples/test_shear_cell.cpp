// examples/shear-cell-2d, shortened: 800 polydisperse disks (r uniform in [0.8, 1.2] mm, d = 2 mm, friction
// 0.5, examples/chute-2d's grains) sheared at constant volume between two rough plates of fixed disks
// (periodic along x, no gravity, the top plate at V = 1 m/s, mean solid fraction 0.75 over the gap), run
// to 1 s (the grains start at the Couette velocity of their slab: steady from about 0.3 s; README.md).
// GDR MiDi 2004 (Eur. Phys. J. E 14, 341) and da Cruz et al. 2005 (PRE 72, 021309): plane shear and
// inclined flows obey one mu(I), phi(I); the reference is the chute's own law, measured on the same
// grains (examples/chute-2d/README.md, base of fixed disks, session 14, I = 0.077-0.203):
// mu = 0.290 + 0.983 I, phi = 0.805 - 0.287 I. Checks, over the window [0.3, 1] s:
//  - the plates' forces: the x-impulse the grains give the two plates equals minus the change of the
//    grains' momentum (nothing else acts on them), to round-off (1e-9 of M V; measured 4e-16);
//  - in the steady state the two plates carry the same stresses: |mean(F_top + F_bottom)| < 10% of the
//    shear force (x) and < 5% of the normal force (y). The mean is the change of the layer's momentum
//    over the window over its length; over the 0.7 s blocks of the full runs at V = 1 m/s (README, 48
//    blocks, four fills) it reached 5.4% (x; rms 0.9-2.7% per fill, 1.9% at this fill) and 1.8% (y):
//    the bounds are five times this fill's rms (x) and nearly three times the largest (y);
//  - a linear bulk velocity profile (5 d from either plate): rms deviation from the least-squares line
//    < 2% of V (measured 0.06-0.16% of V over the full runs, 0.3% here), carrying most of the shear
//    (gamma_dot h / V > 0.6, measured 0.73-0.77: the rest slips at the plates);
//  - mu = tau / P within 0.02 of the chute's line at the measured I, phi_bulk within 0.01 of its phi(I).
//    Bounds: the full runs (README, fills 0.735-0.765, I = 0.11-0.20) lie within 0.005 in mu and 0.0035
//    in phi of the chute's line, whose own points scatter about it by 0.0016 (mu) and 0.0006 (phi) rms;
//    mu over a 0.7 s block of the full runs scatters by 0.0045 (std): 0.02 is the largest deviation
//    plus three such std; 0.01 in phi is three times its largest deviation.
// Fails (checked, README "The test"): frictionless grains (contact.friction = 0: mu = 0.28 against the
// law's 0.64 at I = 0.36), the top plate at rest (grains[9].velocity = [0, 0]: no shear, tau ~ 0).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "example_support.hpp"

namespace grainflow::examples {
namespace {

constexpr double rho_s = 2500;  // the built-in "grain" material
constexpr double d = 2e-3;      // mean diameter
constexpr double L = 0.08;      // period (40 d)
constexpr double V = 1.0;       // top plate's velocity

// Area of a disk (centre height yc, radius r) below height y.
double area_below(double yc, double r, double y) {
  const double s = std::clamp((y - yc) / r, -1.0, 1.0);
  return r * r * (std::asin(s) + s * std::sqrt(1.0 - s * s) + std::numbers::pi / 2);
}

// Height of the top plate's disks' centres: the highest fixed particle of an output.
double top_plate_height(const std::string& dir) {
  const std::string pvd = dir + "/grains.pvd";
  const io::VtkPolyData f = io::read_vtp(io::resolve_pvd_file(pvd, io::read_pvd(pvd).front()));
  const auto& fixed = f.point_data.get("fixed").int32;
  double y = -INFINITY;
  for (std::size_t i = 0; i < f.points.size(); ++i)
    if (fixed[i] != 0) y = std::max(y, f.points[i].y());
  return y;
}

struct ShearResult {
  double P = 0, tau = 0, sum_x = 0, sum_y = 0, impulse_x = 0, momentum_change_x = 0, momentum_scale = 0;
  double gamma_dot = 0, rms = 0, phi_bulk = 0, h = 0, I = 0, mu = 0;
  std::size_t bulk_strips = 0, grains = 0;
};

// y_top: the top plate's height for the profiles (its lowest over the window when it moves; NaN: the
// first output's); h is then its mean less d (mean_top).
ShearResult measure_shear(const std::string& dir, double t0, double t1, double y_top = NAN, double mean_top = NAN) {
  ShearResult s;
  const auto frames = read_frames(dir);
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  if (std::isnan(y_top)) y_top = top_plate_height(dir);
  s.h = (std::isnan(mean_top) ? y_top : mean_top) - d;
  const Frame &f0 = frame_at(frames, t0), &f1 = frame_at(frames, t1);
  s.grains = f1.size();
  // The plates' forces over (f0.time, f1.time]: each row is the mean over its step.
  const auto t = m.column("time"), ftx = m.column("force_top_x"), fty = m.column("force_top_y"),
             fbx = m.column("force_bottom_x"), fby = m.column("force_bottom_y");
  int n = 0;
  double dt_sum = 0, prev = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double step = t[i] - prev;
    prev = t[i];
    if (t[i] <= f0.time + 1e-9 || t[i] > f1.time + 1e-9) continue;
    ++n;
    dt_sum += step;
    s.P += 0.5 * (fty[i] - fby[i]) / L;
    s.tau += 0.5 * (fbx[i] - ftx[i]) / L;
    s.sum_x += (ftx[i] + fbx[i]) / L;
    s.sum_y += (fty[i] + fby[i]) / L;
    s.impulse_x += (ftx[i] + fbx[i]) * step;
  }
  s.P /= n, s.tau /= n, s.sum_x /= n, s.sum_y /= n;
  s.mu = s.tau / s.P;
  auto momentum_x = [](const Frame& f) {
    double p = 0;
    for (std::size_t i = 0; i < f.size(); ++i) p += rho_s * std::numbers::pi * f.r[i] * f.r[i] * f.v[i].x();
    return p;
  };
  s.momentum_change_x = momentum_x(f1) - momentum_x(f0);
  for (std::size_t i = 0; i < f1.size(); ++i) s.momentum_scale += rho_s * std::numbers::pi * f1.r[i] * f1.r[i] * V;
  // Profiles in strips of d/4 between the plates' disks (tops at d/2 and y_top - d/2).
  const double dy = d / 4, y0 = d / 2;
  const int ns = int(std::round((y_top - d) / dy));
  std::vector<double> area(std::size_t(ns), 0.0), mom(std::size_t(ns), 0.0);
  int used = 0;
  for (const Frame& f : frames) {
    if (f.time < t0 - 1e-9 || f.time > t1 + 1e-9) continue;
    ++used;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double yc = f.x[i].y(), r = f.r[i];
      for (int k = std::max(0, int((yc - r - y0) / dy)); k <= std::min(ns - 1, int((yc + r - y0) / dy)); ++k) {
        const double a = area_below(yc, r, y0 + (k + 1) * dy) - area_below(yc, r, y0 + k * dy);
        area[std::size_t(k)] += a;
        mom[std::size_t(k)] += a * f.v[i].x();
      }
    }
  }
  // The bulk: 5 d from either plate's disks (chute-2d's bulk is 5 d from its base and surface); weighted
  // least-squares line u = a + b y.
  double sw = 0, sy = 0, su = 0, syy = 0, syu = 0, phi_sum = 0;
  std::vector<std::size_t> bulk;
  for (int k = 0; k < ns; ++k) {
    const double yc = y0 + (k + 0.5) * dy;
    if (yc < y0 + 5 * d || yc > y_top - d / 2 - 5 * d || area[std::size_t(k)] <= 0) continue;
    bulk.push_back(std::size_t(k));
    const double w = area[std::size_t(k)], u = mom[std::size_t(k)] / w;
    sw += w, sy += w * yc, su += w * u, syy += w * yc * yc, syu += w * yc * u;
    phi_sum += w / (used * L * dy);
  }
  s.bulk_strips = bulk.size();
  s.gamma_dot = (sw * syu - sy * su) / (sw * syy - sy * sy);
  const double a = (su - s.gamma_dot * sy) / sw;
  double dev = 0;
  for (std::size_t k : bulk) {
    const double yc = y0 + (double(k) + 0.5) * dy, u = mom[k] / area[k];
    dev += area[k] * (u - a - s.gamma_dot * yc) * (u - a - s.gamma_dot * yc);
  }
  s.rms = std::sqrt(dev / sw);
  s.phi_bulk = phi_sum / double(bulk.size());
  s.I = s.gamma_dot * d / std::sqrt(s.P / rho_s);
  return s;
}

}  // namespace

TEST(ShearCellExample, PlaneShearBetweenRoughPlatesFollowsTheChutesMuOfI) {
  const double t0 = 0.3, t1 = 1.0;
  const std::string dir = run_example("shear-cell-2d", {"time.end=1", "output.interval=0.01"}, "short");
  const ShearResult s = measure_shear(dir, t0, t1);
  const double mu_chute = 0.290 + 0.983 * s.I, phi_chute = 0.805 - 0.287 * s.I;
  std::printf(
      "[shear-cell-2d] P = %.2f Pa, tau = %.2f Pa, mu = %.4f (chute %.4f), I = %.4f, phi_bulk = %.4f (chute %.4f), "
      "gamma_dot h / V = %.3f, rms %.2f%% of V, sum_x / tau = %.4f, sum_y / P = %.4f, impulse_x + momentum change "
      "%.2e of M V\n",
      s.P, s.tau, s.mu, mu_chute, s.I, s.phi_bulk, phi_chute, s.gamma_dot * s.h / V, 100 * s.rms / V,
      s.sum_x / s.tau, s.sum_y / s.P, (s.impulse_x + s.momentum_change_x) / s.momentum_scale);
  ASSERT_EQ(s.grains, 800u);
  ASSERT_GT(s.bulk_strips, 32u);  // at least 8 d of bulk
  // Newton's third law through the report: the plates' x-impulse is minus the grains' momentum change.
  EXPECT_NEAR(s.impulse_x, -s.momentum_change_x, 1e-9 * s.momentum_scale);
  // Steady: the two plates carry the same stresses.
  ASSERT_GT(s.tau, 0.0);
  ASSERT_GT(s.P, 0.0);
  EXPECT_LT(std::abs(s.sum_x), 0.10 * s.tau);
  EXPECT_LT(std::abs(s.sum_y), 0.05 * s.P);
  // Linear bulk profile carrying most of the shear.
  EXPECT_LT(s.rms, 0.02 * V);
  EXPECT_GT(s.gamma_dot * s.h / V, 0.6);
  // The chute's mu(I) and phi(I).
  EXPECT_NEAR(s.mu, mu_chute, 0.02);
  EXPECT_NEAR(s.phi_bulk, phi_chute, 0.01);
}

// The same cell at imposed pressure (case-pressure.toml: make_case.py shear --pressure 137, the pressure of
// the constant-volume fill 0.75, README): the top plate moves along x at V and is free along y under the
// load -P L (free = ["y"], its mass M its 40 disks'; docs/grains.md, "Fixed sets: motion times, free
// directions"), run to 1 s, window [0.3, 1] s. Checks:
//  - the plate's momentum balance through the report, exact (the implicit solve makes the contact
//    impulses and the plate's velocity one solution): the grains' y-impulse on the plate over the
//    window equals M (v(t1) - v(t0)) + P L (t1 - t0), to 1e-9 of P L (t1 - t0) (round-off of the sums);
//  - its mean P_top (= P + M dv / (L T)) within 1% of P, the plates' y-balance as above;
//  - mu and phi_bulk on the chute's mu(I), phi(I), with the bounds of the constant-volume test above
//    (the same window; the full 10 s run at imposed pressure, V = 1 m/s, gives mu 0.0021 and phi
//    0.0013 above the line, README);
//  - the gap: the same pressure as the 0.75 fill, so the same mean gap, 20.98 d (README), within 2% (the
//    bound on phi_bulk, 0.01 of 0.76, over a window whose gap fluctuates by 0.1 d rms).
// Fails (checked, README "The test"): the load doubled in the case (P = 274 Pa: the momentum balance at
// 137 Pa and P_top fail, 274 Pa measured; the gap, 0.7 s after the start, stays within its 2 %), no load
// (load = [0, 0]: the grains push the plate away, P_top 0.006 Pa, mu 0.73 against the law's 4.3).
TEST(ShearCellExample, PlaneShearAtImposedPressureFollowsTheChutesMuOfI) {
  const double t0 = 0.3, t1 = 1.0, P = 137.0, M = 40 * rho_s * std::numbers::pi * 1e-6;
  const fs::path dir = scratch_root() / "shear-cell-2d-pressure";
  fs::remove_all(dir);
  const sim::Case c = sim::load_case(source_dir() + "/examples/shear-cell-2d/case-pressure.toml",
                                     {"time.end=1", "output.interval=0.01"});
  sim::RunSettings settings;
  settings.output_dir = dir.string();
  settings.quiet = true;
  sim::run_case(c, settings);
  const auto m = io::read_monitor_csv(dir.string() + "/monitors.csv");
  const auto t = m.column("time"), fty = m.column("force_top_y"), y = m.column("position_top_y"),
             vy = m.column("velocity_top_y");
  double impulse = 0, prev = 0, v0 = NAN, v1 = NAN, y_low = INFINITY, y_sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double step = t[i] - prev;
    prev = t[i];
    if (std::abs(t[i] - t0) < 1e-9) v0 = vy[i];
    if (std::abs(t[i] - t1) < 1e-9) v1 = vy[i];
    if (t[i] <= t0 + 1e-9 || t[i] > t1 + 1e-9) continue;
    impulse += fty[i] * step;
    y_low = std::min(y_low, y[i]);
    y_sum += y[i];
    ++n;
  }
  ASSERT_FALSE(std::isnan(v0));
  ASSERT_FALSE(std::isnan(v1));
  const double T = t1 - t0;
  EXPECT_NEAR(impulse, M * (v1 - v0) + P * L * T, 1e-9 * P * L * T) << "the plate's momentum balance";
  const ShearResult s = measure_shear(dir.string(), t0, t1, y_low, y_sum / n);
  const double mu_chute = 0.290 + 0.983 * s.I, phi_chute = 0.805 - 0.287 * s.I;
  std::printf("[shear-cell-2d, P = 137 Pa] P = %.2f Pa, tau = %.2f Pa, mu = %.4f (chute %.4f), I = %.4f, phi_bulk = "
              "%.4f (chute %.4f), gap %.3f d (lowest %.3f d), sum_y / P = %.4f\n",
              s.P, s.tau, s.mu, mu_chute, s.I, s.phi_bulk, phi_chute, s.h / d, (y_low - d) / d, s.sum_y / s.P);
  ASSERT_EQ(s.grains, 800u);
  ASSERT_GT(s.bulk_strips, 32u);
  EXPECT_NEAR(impulse / (L * T), P, 0.01 * P);
  EXPECT_LT(std::abs(s.sum_y), 0.05 * s.P);
  EXPECT_GT(s.gamma_dot * s.h / V, 0.6);
  EXPECT_NEAR(s.mu, mu_chute, 0.02);
  EXPECT_NEAR(s.phi_bulk, phi_chute, 0.01);
  EXPECT_NEAR(s.h / d, 20.98, 0.02 * 20.98);
}

}  // namespace grainflow::examples
