// The figure users feel: 1 s of physical time of 1e4 spheres (d = 2 mm, rho = 2500 kg/m^3, mu = 0.3)
// settling in a box under gravity, from a loose lattice (gap 10 % of d, random velocities 0.1 m/s).
// Outer step dt (default 1 ms) with the automatic sub-stepping; tolerance 1e-6 m absolute (MigFlow's
// examples; 1e-3 r). Prints the wall time, the solver statistics and the end state: rms speed,
// largest residual of the last step and largest geometric overlap at its detection, and the packing
// fraction of the interior (centres more than 5 d from the walls, the floor and the top grain).
// Usage: bench_grains_settle [n_grains=10000] [t_end=1.0] [dim=3] [dt=1e-3]; GRAINFLOW_LOOSE_RESIDUAL=1 in the
// environment uses the interpenetration-only residual (SolverParameters::strict_residual = false);
// GRAINFLOW_RELAXATION=w and GRAINFLOW_RELAXATION_DELAY=k set SolverParameters::relaxation(_delay)
// (default 1.5 and 0, SolverParameters' defaults: over-relaxed sweeps; GRAINFLOW_RELAXATION=1 gives plain NLGS);
// GRAINFLOW_ANDERSON=m and GRAINFLOW_ANDERSON_DELAY=k set SolverParameters::anderson_depth(_delay);
// GRAINFLOW_SYMMETRIC=1 alternates forward and backward sweeps (SolverParameters::symmetric_sweeps);
// GRAINFLOW_NO_SKIP=1 sweeps every contact (SolverParameters::skip_open_contacts = false);
// GRAINFLOW_WORKLIST=theta sets SolverParameters::worklist (worklist sweeps; default 0.5; 0: every sweep full);
// GRAINFLOW_SKIN=s sets SolverParameters::verlet_skin_relative (0: a full detection every sub-step);
// GRAINFLOW_NETWORK=1 turns on the whole-network accelerator (SolverParameters::network_solver),
// GRAINFLOW_NETWORK_DELAY=k and GRAINFLOW_NETWORK_ITERATIONS=m set network_delay / network_iterations;
// GRAINFLOW_CORRECTION=1 turns on the whole-network correction (SolverParameters::network_correction),
// GRAINFLOW_CORRECTION_DELAY=k, GRAINFLOW_CORRECTION_PERIOD=k and GRAINFLOW_CORRECTION_ITERATIONS=m set
// correction_delay / correction_period / correction_iterations;
// GRAINFLOW_EXTRAPOLATION=c sets SolverParameters::warm_start_extrapolation (the extrapolated warm start);
// GRAINFLOW_TOLERANCE=x sets the absolute tolerance [m] (default 1e-6);
// GRAINFLOW_ALLOWED_OVERLAP=s, GRAINFLOW_REST_TOLERANCE=e and GRAINFLOW_REST_SPEED=c set SolverParameters::
// allowed_overlap, rest_tolerance and rest_speed (resting contacts: overlaps below s tol left as they are,
// h |u_n| < e tol between bodies slower than c tol / h);
// GRAINFLOW_SUBSTEP_FACTOR=f and GRAINFLOW_ALERT=a set SolverParameters::substep_factor (the f in the
// sub-step rule n = ceil(f v_max dt / r_min), default 8) and alert_relative (alert distance a r_min, default 0.5);
// GRAINFLOW_TRACE=1 prints each step's sub-steps, sweeps (partial ones), contact updates and contacts on stderr;
// GRAINFLOW_SAVE=file writes the end state (GrainSystem::save), GRAINFLOW_LOAD=file starts from one
// (then t_end is the time simulated from it, and the solver parameters are the loaded ones, then the
// environment's): to measure the resting phase alone.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>

#include "grainflow/core/log.hpp"
#include "grainflow/grains/generation.hpp"

using namespace grainflow;
using namespace grainflow::grains;

template <int dim>
int run(int n, double t_end, double dt) {
  using Vec = typename Dim<dim>::Vec;
  const double r = 1e-3;
  GrainSystem<dim> s;
  s.gravity = Vec::Zero();
  s.gravity[dim - 1] = -9.81;
  s.set_friction(0, 0, 0.3);
  s.parameters.tolerance_absolute = 1e-6;
  // base of the box holds side x side grains, about as tall as wide
  const int side = static_cast<int>(std::ceil(std::pow(n, 1.0 / dim)));
  Vec hi = Vec::Constant(side * 2.2 * r + 2 * r);
  hi[dim - 1] *= 2.0;
  const int box = s.boundaries.add_tag("box");
  s.boundaries.add_box(Vec::Zero(), hi, box);
  fill_lattice(s, Vec::Zero(), hi, RadiusDistribution::constant(r), 2500, 0, 1, n, 0.1, 0.1);
  s.validate(1e-6, Vec::Zero(), hi);
  if (const char* path = std::getenv("GRAINFLOW_LOAD")) {
    std::ifstream in(path, std::ios::binary);
    s.load(in);
  }
  // the environment's solver options (after a load, which restores the saved ones)
  if (std::getenv("GRAINFLOW_LOOSE_RESIDUAL")) s.parameters.strict_residual = false;
  if (std::getenv("GRAINFLOW_NO_SKIP")) s.parameters.skip_open_contacts = false;
  if (const char* w = std::getenv("GRAINFLOW_WORKLIST")) s.parameters.worklist = std::atof(w);
  if (std::getenv("GRAINFLOW_SYMMETRIC")) s.parameters.symmetric_sweeps = true;
  if (const char* k = std::getenv("GRAINFLOW_SKIN")) s.parameters.verlet_skin_relative = std::atof(k);
  if (const char* w = std::getenv("GRAINFLOW_RELAXATION")) s.parameters.relaxation = std::atof(w);
  if (const char* d = std::getenv("GRAINFLOW_RELAXATION_DELAY")) s.parameters.relaxation_delay = std::atoi(d);
  if (const char* m = std::getenv("GRAINFLOW_ANDERSON")) s.parameters.anderson_depth = std::atoi(m);
  if (const char* d = std::getenv("GRAINFLOW_ANDERSON_DELAY")) s.parameters.anderson_delay = std::atoi(d);
  if (std::getenv("GRAINFLOW_NETWORK")) s.parameters.network_solver = true;
  if (const char* d = std::getenv("GRAINFLOW_NETWORK_DELAY")) s.parameters.network_delay = std::atoi(d);
  if (const char* m = std::getenv("GRAINFLOW_NETWORK_ITERATIONS")) s.parameters.network_iterations = std::atoi(m);
  if (std::getenv("GRAINFLOW_CORRECTION")) s.parameters.network_correction = true;
  if (const char* d = std::getenv("GRAINFLOW_CORRECTION_DELAY")) s.parameters.correction_delay = std::atoi(d);
  if (const char* d = std::getenv("GRAINFLOW_CORRECTION_PERIOD")) s.parameters.correction_period = std::atoi(d);
  if (const char* m = std::getenv("GRAINFLOW_CORRECTION_ITERATIONS")) s.parameters.correction_iterations = std::atoi(m);
  if (const char* c = std::getenv("GRAINFLOW_EXTRAPOLATION")) s.parameters.warm_start_extrapolation = std::atof(c);
  if (const char* t = std::getenv("GRAINFLOW_TOLERANCE")) s.parameters.tolerance_absolute = std::atof(t);
  if (const char* o = std::getenv("GRAINFLOW_ALLOWED_OVERLAP")) s.parameters.allowed_overlap = std::atof(o);
  if (const char* t = std::getenv("GRAINFLOW_REST_TOLERANCE")) s.parameters.rest_tolerance = std::atof(t);
  if (const char* v = std::getenv("GRAINFLOW_REST_SPEED")) s.parameters.rest_speed = std::atof(v);
  if (const char* f = std::getenv("GRAINFLOW_SUBSTEP_FACTOR")) s.parameters.substep_factor = std::atof(f);
  if (const char* a = std::getenv("GRAINFLOW_ALERT")) s.parameters.alert_relative = std::atof(a);
  const auto t0 = std::chrono::steady_clock::now();
  long iterations = 0, updates = 0, substeps = 0, halvings = 0, network = 0, partial = 0, corrections = 0,
       correction_iterations = 0, paired_updates = 0, kept = 0, patched = 0;
  StepReport rep;
  const bool trace = std::getenv("GRAINFLOW_TRACE") != nullptr;  // per-step statistics on stderr
  const int n_steps = static_cast<int>(std::lround(t_end / dt));
  for (int k = 0; k < n_steps; ++k) {
    rep = s.step(dt);
    iterations += rep.n_iterations;
    updates += rep.n_contact_updates;
    substeps += rep.n_substeps;
    halvings += rep.n_halvings;
    network += rep.n_network_iterations;
    partial += rep.n_partial_sweeps;
    paired_updates += rep.n_paired_updates;
    kept += rep.n_orders_kept;
    patched += rep.n_orders_patched;
    corrections += rep.n_corrections;
    correction_iterations += rep.n_correction_iterations;
    if (trace)
      std::fprintf(
          stderr, "step %d t %.4f substeps %d sweeps %ld partial %ld updates %ld contacts %d active %d residual %.3g\n",
          k, s.time, rep.n_substeps, rep.n_iterations, rep.n_partial_sweeps, rep.n_contact_updates, rep.n_contacts,
          rep.n_active_contacts, rep.max_interpenetration);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double mass = 0;
  for (std::size_t b = 0; b < s.n_bodies(); ++b) mass += s.mass(static_cast<int>(b));
  if (const char* path = std::getenv("GRAINFLOW_SAVE")) {
    std::ofstream out(path, std::ios::binary);
    s.save(out);
  }
  // interior packing fraction, counting whole grains by their centres
  double top = 0;
  for (const auto& x : s.bodies.x) top = std::max(top, x[dim - 1]);
  const double margin = 10 * r;
  double window = 1, solid = 0;
  for (int k = 0; k < dim; ++k) window *= (k == dim - 1 ? top - margin : hi[k] - margin) - margin;
  for (std::size_t p = 0; p < s.n_particles(); ++p) {
    const Vec x = s.particle_position(static_cast<int>(p));
    bool inside = x[dim - 1] > margin && x[dim - 1] < top - margin;
    for (int k = 0; k < dim - 1; ++k) inside = inside && x[k] > margin && x[k] < hi[k] - margin;
    const double rp = s.particles.radius[p];
    if (inside) solid += dim == 3 ? 4.0 / 3.0 * std::numbers::pi * rp * rp * rp : std::numbers::pi * rp * rp;
  }
  std::printf(
      "%dD settling: %zu grains, %.2f s physical, dt %.3g s, in %.2f s wall; %ld sub-steps, %ld NLGS sweeps "
      "(%ld of them network passes, %ld partial), %.3g contact-iterations (%.3g /s), %ld halvings; final: %d contacts "
      "(%d active), "
      "rms speed %.3g m/s, max residual %.3g m, max overlap %.3g m, packing fraction %.4f, converged %d\n",
      dim, s.n_bodies(), t_end, dt, wall, substeps, iterations, network, partial, static_cast<double>(updates),
      static_cast<double>(updates) / wall, halvings, rep.n_contacts, rep.n_active_contacts,
      std::sqrt(2 * s.kinetic_energy() / mass), rep.max_interpenetration, rep.max_overlap, solid / window,
      rep.converged ? 1 : 0);
  if (s.parameters.network_correction)
    std::printf("network correction: %ld corrections, %ld CG iterations (delay %d, period %d, at most %d each)\n",
                corrections, correction_iterations, s.parameters.correction_delay, s.parameters.correction_period,
                s.parameters.correction_iterations);
  std::printf("paired updates: %ld of the %.3g contact updates; pairs' order kept in %ld solves, patched in %ld\n",
              2 * paired_updates, static_cast<double>(updates), kept, patched);
  std::printf("detection: %ld Verlet list builds for %ld sub-steps (skin %.3g r_min)\n", s.n_neighbour_builds(),
              substeps + halvings, s.parameters.verlet_skin_relative);
  return 0;
}

int main(int argc, char** argv) {
  log::set_level(log::Level::error);
  const int n = argc > 1 ? std::atoi(argv[1]) : 10000;
  const double t_end = argc > 2 ? std::atof(argv[2]) : 1.0;
  const int dim = argc > 3 ? std::atoi(argv[3]) : 3;
  const double dt = argc > 4 ? std::atof(argv[4]) : 1e-3;
  return dim == 2 ? run<2>(n, t_end, dt) : run<3>(n, t_end, dt);
}
