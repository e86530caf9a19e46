// Stand-in for petsc_solver.cpp in builds without PETSc (and so without MPI).
#include <cstdlib>
#include <string>

#include "grainflow/core/error.hpp"
#include "grainflow/fluid/petsc_solver.hpp"

namespace grainflow::fluid {

std::unique_ptr<LinearSolver> make_petsc_solver(const LinearSolverOptions&, int) {
  throw Error("linear solver \"petsc\" is not available: this build of grainflow has no PETSc", "fluid.linear_solver",
              "use linear_solver = \"umfpack\", or install PETSc (Debian: apt-get install petsc-dev) and configure "
              "the build again (cmake finds it through pkg-config)");
}

bool petsc_built() { return false; }

void start_mpi_if_launched() {
  for (const char* variable : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    const char* value = std::getenv(variable);
    if (value && std::atoi(value) > 1)
      throw Error("started by mpirun on " + std::string(value) + " ranks, but this build of grainflow has no MPI",
                  "mpirun",
                  "run grainflow as one process, or build it with PETSc (Debian: apt-get install petsc-dev), whose "
                  "fluid solver runs on MPI ranks");
  }
}

int mpi_rank() { return 0; }
int mpi_size() { return 1; }
bool all_ranks_failed(const std::string&, int, double) { return true; }
void note_step_done() {}

}  // namespace grainflow::fluid
