// The coupled step's throughput (issue 4, "Performance"): grain-steps per second per core including
// the fluid, for a settling suspension of n grains in a closed box of water-like fluid, unresolved
// (h = 3.5 d), from a square/cubic lattice at solid fraction 0.3 in the lower 70% of the box.
// Grains: d = 0.2 mm glass (2500 kg/m^3), frictionless, NSCD with the automatic sub-steps; fluid:
// 1000 kg/m^3, 1e-3 Pa s, walls, P1-P1 with the default direct solver; Di Felice drag, PCM porosity,
// staggered scheme (or GRAINFLOW_SCHEME=pc; GRAINFLOW_EXACT_MOMENTUM=1 for CoupledParameters::exact_momentum;
// GRAINFLOW_NEWTON=1 for CoupledParameters::drag_linearisation = newton, GRAINFLOW_AUTO=1 for automatic);
// dt = 2 ms. One coupled step = porosity, drag, fluid
// solve, forces, grain sub-steps. Timed: CPU time (user + sys, getrusage) of `steps` steps after 6
// warm-up steps; run with OMP_NUM_THREADS=1 for per-core figures.
// Usage: bench_coupled [n_grains=10000] [dim=2] [steps=10]; GRAINFLOW_TRACE=1 prints each step's
// sub-steps, largest grain speed and implicit factor on stderr, then (after a ';') the contact solver's
// sweeps and updates and the step's times; GRAINFLOW_REUSE=0 factorises afresh
// for every fluid solve instead of reusing the factorisation (fluid::Parameters::reuse_factorisation,
// on by default). Measurements of alternatives (other iterates than the defaults): GRAINFLOW_SOLVER=petsc
// solves the fluid with PETSc (GMRES + GAMG, relative tolerance 1e-8; builds with PETSc), GRAINFLOW_ALERT=a
// sets the grains' alert distance to a r_min (0.5 by default).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numbers>

#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/mesh/mesh.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double system_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_stime.tv_usec);
}

template <int dim>
int run(int n_target, int steps) {
  using Vec = Vec<dim>;
  const double d = 2e-4, phi = 0.3, h = 3.5 * d;
  const double grain_volume = dim == 2 ? std::numbers::pi * d * d / 4 : std::numbers::pi * d * d * d / 6;
  const double spacing = std::pow(grain_volume / phi, 1.0 / dim);
  const int per_side = static_cast<int>(std::ceil(std::pow(n_target / 0.7, 1.0 / dim)));  // lattice columns
  const double side = per_side * spacing;
  const int cells = static_cast<int>(std::ceil(side / h));
  std::array<int, dim> n_cells;
  n_cells.fill(cells);
  const auto m = mesh::structured_box<dim>(Vec::Zero(), Vec::Constant(cells * h), n_cells);
  Vec gravity = Vec::Zero();
  gravity[dim - 1] = -9.81;

  fluid::Parameters<dim> fp;
  fp.density = 1000.0;
  fp.viscosity = 1e-3;
  fp.gravity = gravity;
  const char* reuse = std::getenv("GRAINFLOW_REUSE");  // Parameters::reuse_factorisation
  fp.reuse_factorisation = reuse == nullptr || std::strcmp(reuse, "0") != 0;
  // GRAINFLOW_SOLVER=petsc: the PETSc solver with its defaults (GMRES, GAMG, relative tolerance 1e-8;
  // builds with PETSc only): not the UMFPACK iterates, a measurement of the alternative
  const char* solver = std::getenv("GRAINFLOW_SOLVER");
  fluid::LinearSolverOptions solver_options;
  if (solver != nullptr) solver_options.solver = solver;
  fluid::Solver<dim> fluid(m, fp, fluid::make_linear_solver(solver_options, dim));
  for (const char* name : {"left", "right", "bottom", "top", "back", "front"})
    if (m.has_physical_name(name)) fluid.set_wall(name);

  grains::GrainSystem<dim> grains;
  // GRAINFLOW_ALERT=a: the alert distance a r_min (SolverParameters::alert_relative, 0.5 by default;
  // other iterates: a measurement of what the lattice's listed open contacts cost)
  if (const char* alert = std::getenv("GRAINFLOW_ALERT")) grains.parameters.alert_relative = std::atof(alert);
  grains.gravity = gravity;
  grains.boundaries.add_box(Vec::Zero(), Vec::Constant(cells * h), grains.boundaries.add_tag("box"));
  int n = 0;
  const int layers = static_cast<int>(std::ceil(n_target / std::pow(per_side, dim - 1)));
  for (int k = 0; k < layers && n < n_target; ++k) {
    const int in_layer = static_cast<int>(std::pow(per_side, dim - 1));
    for (int i = 0; i < in_layer && n < n_target; ++i, ++n) {
      Vec x;
      x[0] = (i % per_side + 0.5) * spacing;
      if constexpr (dim == 3) x[1] = (i / per_side + 0.5) * spacing;
      x[dim - 1] = (k + 0.5) * spacing;
      grains.add_grain(x, 0.5 * d, 2500.0, 0);
    }
  }
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.compute_divergence = false;
  if (const char* s = std::getenv("GRAINFLOW_SCHEME"); s && std::strcmp(s, "pc") == 0)
    cp.scheme = CouplingScheme::predictor_corrector;
  cp.exact_momentum = std::getenv("GRAINFLOW_EXACT_MOMENTUM") != nullptr;
  if (std::getenv("GRAINFLOW_NEWTON") != nullptr) cp.drag_linearisation = DragLinearisation::newton;
  if (std::getenv("GRAINFLOW_AUTO") != nullptr) cp.drag_linearisation = DragLinearisation::automatic;
  CoupledStepper<dim> stepper(grains, fluid, m, cp);
  const double dt = 2e-3;
  // Warm-up: the fluid's symbolic factorisation, and the start-up transient (the first steps' pressure
  // response throws the suspension's edge grains to ~0.1 m/s and 20 sub-steps per step, against 8 at
  // the settling speed, measured with GRAINFLOW_TRACE).
  const int warm_up = 6;
  const bool trace = std::getenv("GRAINFLOW_TRACE") != nullptr;
  auto print_trace = [&](int s, const CoupledReport& r) {
    if (!trace) return;
    double v_max = 0.0;
    for (const auto& v : grains.bodies.v) v_max = std::max(v_max, v.norm());
    std::fprintf(stderr,
                 "step %d: %d sub-steps, max |v| %.3e m/s, max beta dt/m %.2f, max phi %.3f, fluid %d linear "
                 "iterations, %d factorisations; sweeps %ld (partial %ld, marked %ld), updates %ld (paired %ld), contacts %d "
                 "(active %d), halvings %d; fluid assembly %.2f ms, solve %.2f ms, grains %.2f ms, coupling %.2f ms\n",
                 s, r.grains.n_substeps, v_max, r.max_implicit_factor, r.max_solid_fraction,
                 r.fluid.n_linear_iterations, r.fluid.n_factorisations, r.grains.n_iterations, r.grains.n_partial_sweeps, r.grains.n_marked_sweeps,
                 r.grains.n_contact_updates, r.grains.n_paired_updates, r.grains.n_contacts, r.grains.n_active_contacts,
                 r.grains.n_halvings, 1e3 * r.fluid.assembly_seconds, 1e3 * r.fluid.solve_seconds, 1e3 * r.grain_seconds,
                 1e3 * r.coupling_seconds);
  };
  for (int s = 0; s < warm_up; ++s) print_trace(s, stepper.step(dt));
  const double cpu0 = cpu_seconds(), system0 = system_seconds();
  const auto wall0 = std::chrono::steady_clock::now();
  double fluid_wall = 0.0, grain_cpu = 0.0, coupling_cpu = 0.0;
  long substeps = 0, contacts = 0, fluid_solves = 0, linear_iterations = 0, factorisations = 0;
  for (int s = 0; s < steps; ++s) {
    const auto r = stepper.step(dt);
    print_trace(s + warm_up, r);
    fluid_wall += r.fluid.assembly_seconds + r.fluid.solve_seconds;
    substeps += r.grains.n_substeps + r.grains_predictor.n_substeps;
    grain_cpu += r.grain_seconds;
    coupling_cpu += r.coupling_seconds;
    contacts += r.grains.n_contacts;
    fluid_solves += r.fluid.n_iterations;
    linear_iterations += r.fluid.n_linear_iterations;
    factorisations += r.fluid.n_factorisations;
  }
  const double cpu = cpu_seconds() - cpu0;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double system = system_seconds() - system0;
  std::printf(
      "coupled %dD: %d grains, %d nodes, %d elements, %s, %d steps of %.0e s: CPU %.3f s/step, wall %.3f s/step "
      "(fluid assembly+solve %.0f%% of wall), %.1f grain sub-steps/step, %.0f contacts; "
      "%.3g grain-steps/s/core (coupled steps), %.3g grain-sub-steps/s/core\n",
      dim, n, m.n_nodes(), m.n_simplices(),
      cp.scheme == CouplingScheme::staggered ? "staggered" : "predictor-corrector", steps, dt, cpu / steps,
      wall / steps, 100.0 * fluid_wall / wall, static_cast<double>(substeps) / steps,
      static_cast<double>(contacts) / steps, n * static_cast<double>(steps) / cpu,
      n * static_cast<double>(substeps) / cpu);
  // The split of the CPU time: the grains' sub-steps, the stepper's own work (porosity, drag, forces),
  // the rest (the fluid step); and the system time's share of it.
  std::printf(
      "  CPU split: grains %.1f%%, coupling (porosity, drag, forces) %.1f%% (%.2f ms/step), fluid %.1f%%; "
      "system time %.1f%% of the CPU\n",
      100.0 * grain_cpu / cpu, 100.0 * coupling_cpu / cpu, 1e3 * coupling_cpu / steps,
      100.0 * (cpu - grain_cpu - coupling_cpu) / cpu, 100.0 * system / cpu);
  // GRAINFLOW_REUSE: GMRES iterations per solve (a direct solve counts 1) and fresh factorisations.
  std::printf("  fluid: %ld linear solves, %.2f linear iterations per solve, %ld numeric factorisations%s\n",
              fluid_solves, static_cast<double>(linear_iterations) / static_cast<double>(fluid_solves), factorisations,
              fluid.linear_solver().name() != "umfpack" ? (" (" + fluid.linear_solver().name() + ")").c_str()
              : fp.reuse_factorisation                 ? " (factorisation reuse)"
                                                       : "");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 10000;
  const int dim = argc > 2 ? std::atoi(argv[2]) : 2;
  const int steps = argc > 3 ? std::atoi(argv[3]) : 10;
  if (n < 1 || steps < 1 || (dim != 2 && dim != 3)) {
    std::fprintf(stderr, "usage: bench_coupled [n_grains >= 1] [dim = 2 or 3] [steps >= 1]\n");
    return 2;
  }
  return dim == 2 ? run<2>(n, steps) : run<3>(n, steps);
}
