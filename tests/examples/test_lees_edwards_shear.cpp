// examples/shear-cell-2d/case-lees-edwards.toml, shortened to 2 s: the shear cell's 800 polydisperse disks
// (r uniform in [0.8, 1.2] mm, d = 2 mm, friction 0.5, examples/chute-2d's grains) in homogeneous simple
// shear between Lees-Edwards boundaries (docs/grains.md, "Lees-Edwards boundaries"): no plates, periodic
// along x (80 mm) and y (41.8 mm), shear rate 24 1/s, constant volume (solid fraction 0.7528), started
// on the affine field. GDR MiDi 2004 (Eur. Phys. J. E 14, 341), da Cruz et al. 2005 (PRE 72, 021309):
// plane shear obeys the local law mu(I), phi(I) measured on inclines; the reference is the chute's,
// measured on the same grains (examples/chute-2d/README.md, I = 0.077-0.203): mu = 0.290 + 0.983 I,
// phi = 0.805 - 0.287 I. From monitors.csv (the box's mean stress, compression positive: the step means
// of the contact part plus the kinetic part relative to the affine field), over [0.3, 2] s in 5 blocks:
// P = sigma_yy, tau = -sigma_xy, mu = tau / P, I = gamma_dot d / sqrt(P / rho_s). Checks:
//  - the stress tensor is symmetric: |sigma_xy - sigma_yx| < 1% of tau (the box's torque balance; the
//    contact part alone is f x l summed, symmetric only in the mean);
//  - mu within b_mu of the chute's line at the measured I, phi (the box's, exact) within b_phi of its
//    phi(I): b = the walled cell's largest deviation from the chute's law over I = 0.11-0.20 (README:
//    0.005 in mu, 0.0035 in phi) plus three standard errors of the block means (mu's and, through the
//    line's slope, I's). The full 5 s run (docs/grains.md, "Lees-Edwards boundaries") measured mu 0.0028 and
//    phi 0.0019 above the line.
// Fails (checked with the earlier sub-step rule, docs/grains.md): the velocity jump left out of the sweeps (mu 0.375 at
// I = 0.200, 0.111 below the line), frictionless grains (contact.friction = 0: mu 0.440 at I = 0.404, law 0.687).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "example_support.hpp"

namespace grainflow::examples {

TEST(ShearCellExample, LeesEdwardsHomogeneousShearFollowsTheChutesMuOfI) {
  constexpr double rho_s = 2500, d = 2e-3, gamma_dot = 24.0, lx = 0.08, ly = 0.0418;
  const double t0 = 0.3, t1 = 2.0;
  const int n_blocks = 5;
  const fs::path dir = scratch_root() / "shear-cell-2d-lees-edwards";
  fs::remove_all(dir);
  const sim::Case c = sim::load_case(source_dir() + "/examples/shear-cell-2d/case-lees-edwards.toml",
                                     {"time.end=2", "output.interval=0.1"});
  sim::RunSettings settings;
  settings.output_dir = dir.string();
  settings.quiet = true;
  sim::run_case(c, settings);
  const auto m = io::read_monitor_csv(dir.string() + "/monitors.csv");
  const auto t = m.column("time");
  auto total = [&](const std::string& ij) {
    const auto a = m.column("stress_" + ij), b = m.column("kinetic_stress_" + ij);
    std::vector<double> s(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) s[i] = a[i] + b[i];
    return s;
  };
  const auto sxy = total("xy"), syx = total("yx"), syy = total("yy");
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] > t0 + 1e-9 && t[i] <= t1 + 1e-9) rows.push_back(i);
  ASSERT_GT(rows.size(), 1000u);
  auto block_stats = [&](auto value) {  // mean over the window, standard error of the block means
    std::vector<double> means;
    for (int k = 0; k < n_blocks; ++k) {
      const std::size_t a = rows.size() * std::size_t(k) / n_blocks, b = rows.size() * std::size_t(k + 1) / n_blocks;
      double xy = 0, yy = 0;
      for (std::size_t r = a; r < b; ++r) xy += sxy[rows[r]], yy += syy[rows[r]];
      means.push_back(value(xy / double(b - a), yy / double(b - a)));
    }
    double mean = 0, var = 0;
    for (double x : means) mean += x / n_blocks;
    for (double x : means) var += (x - mean) * (x - mean) / (n_blocks - 1);
    return std::sqrt(var / n_blocks);
  };
  double tau = 0, P = 0, asym = 0;
  for (std::size_t r : rows) tau -= sxy[r], P += syy[r], asym += sxy[r] - syx[r];
  tau /= double(rows.size()), P /= double(rows.size()), asym /= double(rows.size());
  const double mu = tau / P, I = gamma_dot * d / std::sqrt(P / rho_s);
  const double se_mu = block_stats([](double xy, double yy) { return -xy / yy; });
  const double se_I = block_stats([&](double, double yy) { return gamma_dot * d / std::sqrt(yy / rho_s); });
  // the box's solid fraction, from the first output
  const auto frames = read_frames(dir.string());
  double area = 0;
  for (double r : frames.front().r) area += std::numbers::pi * r * r;
  const double phi = area / (lx * ly);
  const double mu_chute = 0.290 + 0.983 * I, phi_chute = 0.805 - 0.287 * I;
  const double b_mu = 0.005 + 3 * se_mu + 0.983 * 3 * se_I, b_phi = 0.0035 + 0.287 * 3 * se_I;
  std::printf(
      "[shear-cell-2d, Lees-Edwards] P = %.2f Pa, tau = %.2f Pa, mu = %.4f +- %.4f (chute %.4f, bound %.4f), "
      "I = %.4f +- %.4f, phi = %.4f (chute %.4f, bound %.4f), (sigma_xy - sigma_yx) / tau = %.2e\n",
      P, tau, mu, se_mu, mu_chute, b_mu, I, se_I, phi, phi_chute, b_phi, asym / tau);
  ASSERT_EQ(frames.front().size(), 800u);
  ASSERT_GT(tau, 0.0);
  ASSERT_GT(P, 0.0);
  EXPECT_LT(std::abs(asym), 0.01 * tau);
  EXPECT_NEAR(mu, mu_chute, b_mu);
  EXPECT_NEAR(phi, phi_chute, b_phi);
}

}  // namespace grainflow::examples
