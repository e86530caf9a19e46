// The brute-force friction tests' search of a circle: the angle th in [0, 2 pi) that minimises f(th) on
// |p| = r (f the local problem's objective at p = r (cos th, sin th)), by 4096 samples and golden-section
// refinement around the best one (long double). Shared by test_anisotropic_friction.cpp and
// test_set_friction.cpp.
#pragma once

#include <cmath>
#include <numbers>

namespace grainflow::grains::test {

template <class F>
long double best_angle_on_circle(F f) {
  constexpr int n = 4096;
  const long double two_pi = 2.0L * std::numbers::pi_v<long double>;
  int best = 0;
  long double fb = f(0.0L);
  for (int i = 1; i < n; ++i) {
    const long double fi = f(two_pi * i / n);
    if (fi < fb) fb = fi, best = i;
  }
  long double lo = two_pi * (best - 1) / n, hi = two_pi * (best + 1) / n;
  const long double gr = (std::sqrt(5.0L) - 1.0L) / 2.0L;
  for (int it = 0; it < 200; ++it) {
    const long double a = hi - gr * (hi - lo), b = lo + gr * (hi - lo);
    if (f(a) < f(b))
      hi = b;
    else
      lo = a;
  }
  return 0.5L * (lo + hi);
}

}  // namespace grainflow::grains::test
