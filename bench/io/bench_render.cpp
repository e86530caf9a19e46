// Rendering a state to a picture (what `grainflow render` and the run's pictures cost): n disks
// packed in a box (2D) and n spheres at random in a slab seen obliquely (3D), 1600 px wide,
// coloured by height. Counter: grains drawn per second.
// Run: bench_render [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "grainflow/io/render.hpp"

using namespace grainflow;
using namespace grainflow::io;

static void BM_RenderDisks(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int nx = static_cast<int>(std::sqrt(1.6 * n)), ny = n / nx;
  const double r = 1e-3;
  Scene2D s;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> jitter(0.8, 1.0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      s.centers.emplace_back((2 * i + 1 + (j % 2)) * r, (1 + 1.732 * j) * r);
      s.radii.push_back(r * jitter(rng));
      s.values.push_back(s.centers.back().y());
    }
  RenderOptions o;
  o.width_px = 1600;
  o.field_name = "height [m]";
  for (auto _ : state) benchmark::DoNotOptimize(render(s, o));
  state.counters["grains/s"] = benchmark::Counter(double(s.centers.size()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RenderDisks)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

static void BM_RenderSpheres(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Scene3D s;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    s.centers.emplace_back(u(rng), 0.5 * u(rng), 0.3 * u(rng));
    s.radii.push_back(0.004);
    s.values.push_back(s.centers.back().z());
  }
  RenderOptions o;
  o.width_px = 1600;
  o.view = View3D::oblique();
  o.field_name = "z [m]";
  for (auto _ : state) benchmark::DoNotOptimize(render(s, o));
  state.counters["grains/s"] = benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RenderSpheres)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
