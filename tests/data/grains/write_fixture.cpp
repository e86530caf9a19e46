// Writes a small 2D grains checkpoint with the grainflow sources it is compiled against (an old
// commit's), and the state it holds as text (%.17g) for the reading test to compare with.
#include <cstdio>
#include <fstream>

#include "grainflow/grains/grain_system.hpp"

using namespace grainflow;
using namespace grainflow::grains;

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  GrainSystem<2> s;
  s.gravity = Vec2(0, -9.81);
  s.set_friction(0, 0, 0.4);
  const int box = s.boundaries.add_tag("box");
  s.boundaries.add_box(Vec2(0, 0), Vec2(0.02, 0.03), box);
  const int blade = s.boundaries.add_tag("blade");
  s.boundaries.add_mesh({Vec2(0.004, 0.02), Vec2(0.008, 0.02)}, {{0, 1}}, {blade});
  s.boundaries.set_motion(blade, Vec2(0.01, 0), Dim<2>::Spin(2.0), Vec2(0.006, 0.02));
  // three disks side by side on the floor, one above
  s.add_grain(Vec2(0.005, 0.002), 0.002, 2500, 0);
  s.add_grain(Vec2(0.0091, 0.002), 0.002, 2500, 0);
  s.add_grain(Vec2(0.0132, 0.002), 0.002, 2500, 0);
  s.add_grain(Vec2(0.0071, 0.0068), 0.0025, 2500, 0, Vec2(0.01, -0.05));
  // distinctive solver parameters, to check that the checkpoint's are the ones read
  s.parameters.relaxation = 1.25;
  s.parameters.max_iterations = 777;
  s.parameters.min_substeps = 2;
  for (int k = 0; k < 20; ++k) s.step(1e-3);
  std::ofstream out(argv[1], std::ios::binary);
  s.save(out);
  FILE* f = std::fopen(argv[2], "w");
  std::fprintf(f, "# time %.17g\n# body,x,y,vx,vy,omega\n", s.time);
  for (std::size_t b = 0; b < s.n_bodies(); ++b)
    std::fprintf(f, "%zu,%.17g,%.17g,%.17g,%.17g,%.17g\n", b, s.bodies.x[b][0], s.bodies.x[b][1], s.bodies.v[b][0],
                 s.bodies.v[b][1], s.bodies.omega[b][0]);
  std::fclose(f);
  return 0;
}
