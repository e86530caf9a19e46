// PETSc back end: the fluid system as an AIJ matrix with block size dim + 1 on PETSC_COMM_WORLD,
// solved by a Krylov method (KSP) with a preconditioner chosen in the case file.
//
// The default preconditioner for the stabilised P1-P1 system is algebraic multigrid on the whole
// (u, p) system: PSPG gives the pressure block a Laplacian, so node-wise aggregation (GAMG, block
// size dim + 1) with ILU(0) smoothing, which handles the coupling inside a node, converges in a
// number of iterations independent of the mesh size (measured: docs/performance.md). The
// alternative is a Schur-complement field split (Elman, Silvester & Wathen, "Finite Elements and
// Fast Iterative Solvers", 2nd ed. 2014, ch. 9; PETSc manual, PCFIELDSPLIT):
//   P = [A 0; B S]  (lower factor),  S ~ C - B diag(A)^-1 B^T  ("selfp"),
// with one BoomerAMG V-cycle for A (velocity) and one for S (pressure); its iterations grow with
// the mesh (one V-cycle on the "selfp" S converges slowly) and it is there to experiment with.
//
// MPI: PETSc is initialised once per process (a singleton run needs no mpirun; under mpirun on
// several ranks, start_mpi_if_launched at the start of main). On several ranks the solve is
// distributed over PETSC_COMM_WORLD: partition() gives each rank a slab of nodes (contiguous
// blocks of the nodes sorted along the mesh's longest axis, periodic images with their sources),
// numbered contiguously per rank in PETSc's order, so each rank owns the dim + 1 rows of its nodes
// in an MPIAIJ matrix. The fluid assembles those rows completely from the elements touching its
// nodes (no off-rank contributions to exchange), hands them over in its own numbering, and gets
// the whole solution back on every rank (VecScatterCreateToAll).
#include "grainflow/fluid/petsc_solver.hpp"

#include <petscksp.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"

namespace grainflow::fluid {

namespace {

constexpr const char* where = "fluid linear solver (PETSc)";

void check(PetscErrorCode code, const char* call) {
  if (code == 0) return;
  const char* text = nullptr;
  PetscErrorMessage(code, &text, nullptr);
  throw Error(std::string(call) + " failed: " + (text ? text : "PETSc error " + std::to_string(code)), where,
              "check fluid.petsc (ksp, preconditioner, options); linear_solver = \"umfpack\" is the direct solver");
}

// The number of ranks mpirun started this process with (1 when it did not).
int launched_ranks() {
  for (const char* variable : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* value = std::getenv(variable)) return std::max(1, std::atoi(value));
  return 1;
}

// PETSc lives once per process: initialised by the first solver (or by start_mpi_if_launched),
// finalised at exit (after every solver is gone, as solvers are not static objects).
class PetscRuntime {
 public:
  static PetscRuntime& instance() {
    static PetscRuntime runtime;
    return runtime;
  }
  static bool started() {
    PetscBool initialised = PETSC_FALSE;
    PetscInitialized(&initialised);
    return initialised == PETSC_TRUE;
  }
  // A fresh options prefix per solver, so that two solvers in a process keep their own settings.
  std::string next_prefix() { return "gf" + std::to_string(++n_solvers_) + "_"; }
  int rank() const { return rank_; }
  int size() const { return size_; }
  // A communicator of its own for the error agreement (all_ranks_failed), so that its collective
  // cannot match one that another rank is blocked in.
  MPI_Comm error_communicator() const { return error_communicator_; }
  // The step intervals that bound how long a failed rank waits for the others (all_ranks_failed).
  void note_time() {
    intervals_.note(std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count());
  }
  double error_wait_seconds(double floor_seconds) const { return intervals_.wait_seconds(floor_seconds); }

 private:
  PetscRuntime() {
    if (!started()) {
      // grainflow (and Python) keep their own handling of crashes and signals.
      check(PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr), "PetscOptionsSetValue");
      check(PetscInitializeNoArguments(), "PetscInitialize");
      owner_ = true;
    }
    // Errors come back as codes (turned into grainflow::Error) instead of PETSc's printed trace.
    PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank_);
    MPI_Comm_size(PETSC_COMM_WORLD, &size_);
    if (size_ > 1) MPI_Comm_dup(PETSC_COMM_WORLD, &error_communicator_);
    note_time();
  }
  ~PetscRuntime() {
    if (error_communicator_ != MPI_COMM_NULL) MPI_Comm_free(&error_communicator_);
    if (owner_) PetscFinalize();
  }
  bool owner_ = false;
  int n_solvers_ = 0;
  int rank_ = 0, size_ = 1;
  MPI_Comm error_communicator_ = MPI_COMM_NULL;
  StepIntervals intervals_;
};

std::string number(double x) {
  std::ostringstream out;
  out << std::setprecision(17) << x;
  return out.str();
}

// "-ksp_monitor -pc_type ilu" -> "-gf1_ksp_monitor -gf1_pc_type ilu": option names get the prefix,
// values (including negative numbers) do not.
std::string prefixed(const std::string& options, const std::string& prefix) {
  std::istringstream in(options);
  std::string token, out;
  while (in >> token) {
    const bool name =
        token.size() > 1 && token[0] == '-' && !std::isdigit(static_cast<unsigned char>(token[1])) && token[1] != '.';
    if (name) {
      out += '-';
      out += prefix;
      out.append(token, 1);
    } else {
      out += token;
    }
    out += ' ';
  }
  return out;
}

class PetscSolver final : public LinearSolver {
 public:
  PetscSolver(const LinearSolverOptions& options, int dim) : options_(options), dim_(dim) {
    PetscRuntime& runtime = PetscRuntime::instance();
    rank_ = runtime.rank();
    n_ranks_ = runtime.size();
    prefix_ = runtime.next_prefix();
    set_default_options();
    check(PetscOptionsInsertString(nullptr, prefixed(options_.options, prefix_).c_str()), "fluid.petsc.options");
    check(KSPCreate(PETSC_COMM_WORLD, &ksp_), "KSPCreate");
    check(KSPSetOptionsPrefix(ksp_, prefix_.c_str()), "KSPSetOptionsPrefix");
    check(KSPSetFromOptions(ksp_), "KSPSetFromOptions");
  }
  ~PetscSolver() override {
    destroy_system();
    KSPDestroy(&ksp_);
  }
  PetscSolver(const PetscSolver&) = delete;
  PetscSolver& operator=(const PetscSolver&) = delete;

  NodePartition partition(const std::vector<double>& coordinates, const std::vector<int>& follow) override {
    owner_.clear();
    if (n_ranks_ == 1) return {};
    destroy_system();  // a new partition: the next factorise numbers the rows again
    const std::size_t n_nodes = coordinates.size() / std::size_t(dim_);
    check_same_mesh(coordinates);
    // Slabs along the longest axis of the bounding box: compact parts with an interface of the
    // mesh's cross-section, the same on every rank (a stable sort of replicated data).
    std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < n_nodes; ++i)
      for (int d = 0; d < dim_; ++d) {
        const double x = coordinates[i * std::size_t(dim_) + std::size_t(d)];
        lo[std::size_t(d)] = std::min(lo[std::size_t(d)], x);
        hi[std::size_t(d)] = std::max(hi[std::size_t(d)], x);
      }
    int axis = 0;
    for (int d = 1; d < dim_; ++d)
      if (hi[std::size_t(d)] - lo[std::size_t(d)] > hi[std::size_t(axis)] - lo[std::size_t(axis)]) axis = d;
    std::vector<int> order(n_nodes);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int i, int j) {
      return coordinates[std::size_t(i) * std::size_t(dim_) + std::size_t(axis)] <
             coordinates[std::size_t(j) * std::size_t(dim_) + std::size_t(axis)];
    });
    owner_.assign(n_nodes, 0);
    for (std::size_t k = 0; k < n_nodes; ++k)
      owner_[std::size_t(order[k])] =
          static_cast<int>(static_cast<long long>(k) * n_ranks_ / static_cast<long long>(n_nodes));
    for (std::size_t i = 0; i < n_nodes && i < follow.size(); ++i)
      if (follow[i] >= 0) owner_[i] = owner_[std::size_t(follow[i])];
    NodePartition p;
    p.rank = rank_;
    p.n_ranks = n_ranks_;
    p.owner = owner_;
    return p;
  }

  void sum_over_ranks(std::vector<double>& v) const override {
    if (n_ranks_ > 1 && !v.empty())
      check(MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD),
            "MPI_Allreduce");
  }

  void analyse(const CsrMatrix& a) override {
    const int nd = dim_ + 1;
    if (a.n_rows % nd != 0)
      throw Error(
          "the matrix has " + std::to_string(a.n_rows) + " rows, not a multiple of dim + 1 = " + std::to_string(nd),
          where);
    destroy_system();
    number_nodes(a.n_rows / nd);
    // This rank's rows in PETSc's numbering: the rows of a node share one pattern, whose neighbour
    // blocks are put in PETSc's column order once per node (node_columns_, value_order_).
    const std::size_t n_local = local_nodes_.size();
    node_start_.assign(n_local + 1, 0);
    node_columns_.clear();
    value_order_.clear();
    std::vector<int> blocks;
    for (std::size_t ln = 0; ln < n_local; ++ln) {
      const int row = local_nodes_[ln] * nd;
      const int begin = a.row_offsets[std::size_t(row)], length = a.row_offsets[std::size_t(row) + 1] - begin;
      if (length == 0 || length % nd != 0)
        throw Error("row " + std::to_string(row) + " of this rank's node is empty or not in blocks of dim + 1", where);
      blocks.resize(std::size_t(length / nd));
      std::iota(blocks.begin(), blocks.end(), 0);
      auto node_of_block = [&](int k) { return petsc_node_[std::size_t(a.columns[std::size_t(begin + k * nd)] / nd)]; };
      std::sort(blocks.begin(), blocks.end(), [&](int k, int l) { return node_of_block(k) < node_of_block(l); });
      for (int k : blocks)
        for (int d = 0; d < nd; ++d) {
          node_columns_.push_back(PetscInt(node_of_block(k)) * nd + d);
          value_order_.push_back(k * nd + d);
        }
      node_start_[ln + 1] = static_cast<int>(node_columns_.size());
    }
    const PetscInt n_local_rows = PetscInt(n_local) * nd;
    std::vector<PetscInt> offsets(std::size_t(n_local_rows) + 1, 0), columns;
    columns.reserve(node_columns_.size() * std::size_t(nd));
    for (std::size_t ln = 0; ln < n_local; ++ln)
      for (int c = 0; c < nd; ++c) {
        columns.insert(columns.end(), node_columns_.begin() + node_start_[ln],
                       node_columns_.begin() + node_start_[ln + 1]);
        offsets[ln * std::size_t(nd) + std::size_t(c) + 1] = PetscInt(columns.size());
      }
    check(MatCreate(PETSC_COMM_WORLD, &a_), "MatCreate");
    check(MatSetSizes(a_, n_local_rows, n_local_rows, PETSC_DETERMINE, PETSC_DETERMINE), "MatSetSizes");
    check(MatSetType(a_, MATAIJ), "MatSetType");
    check(MatSetBlockSize(a_, nd), "MatSetBlockSize");
    // Only the call matching the matrix type (sequential or MPI) acts; the other is a no-op.
    check(MatSeqAIJSetPreallocationCSR(a_, offsets.data(), columns.data(), nullptr), "MatSetPreallocation");
    check(MatMPIAIJSetPreallocationCSR(a_, offsets.data(), columns.data(), nullptr), "MatSetPreallocation");
    check(MatSetOption(a_, MAT_NEW_NONZERO_LOCATION_ERR, PETSC_TRUE), "MatSetOption");
    check(MatCreateVecs(a_, &x_, &b_), "MatCreateVecs");
    check(MatGetOwnershipRange(a_, &row_start_, nullptr), "MatGetOwnershipRange");
    if (n_ranks_ > 1) {
      check(VecScatterCreateToAll(x_, &gather_, &x_all_), "VecScatterCreateToAll");
      report_distribution(n_local_rows, a.n_rows);
    }
    n_rows_ = a.n_rows;
    n_nonzeros_ = a.n_nonzeros();
  }

  void factorise(const CsrMatrix& a) override {
    if (!a_ || a.n_rows != n_rows_ || a.n_nonzeros() != n_nonzeros_) analyse(a);
    order_velocity_rows(a);
    const int nd = dim_ + 1;
    // Local row i of the PETSc matrix is row source_row_[i] of a, its values in PETSc's column order.
    for (std::size_t i = 0; i < source_row_.size(); ++i) {
      const std::size_t ln = i / std::size_t(nd);
      const int from = source_row_[i], begin = a.row_offsets[std::size_t(from)];
      const int start = node_start_[ln], n = node_start_[ln + 1] - start;
      values_.resize(std::size_t(n));
      for (int k = 0; k < n; ++k)
        values_[std::size_t(k)] = a.values[std::size_t(begin + value_order_[std::size_t(start + k)])];
      const PetscInt row = row_start_ + PetscInt(i);
      check(MatSetValues(a_, 1, &row, n, node_columns_.data() + start, values_.data(), INSERT_VALUES), "MatSetValues");
    }
    check(MatAssemblyBegin(a_, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
    check(MatAssemblyEnd(a_, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
    // New values: the preconditioner (AMG hierarchy, ILU factors) is built again for them.
    check(KSPSetOperators(ksp_, a_, a_), "KSPSetOperators");
    check(KSPSetUp(ksp_), "KSPSetUp (preconditioner)");
  }

  void solve(const std::vector<double>& b, std::vector<double>& x) override {
    if (!a_) throw Error("solve before factorise", where);
    PetscScalar* v = nullptr;
    check(VecGetArray(b_, &v), "VecGetArray");
    for (std::size_t i = 0; i < source_row_.size(); ++i) v[i] = b[std::size_t(source_row_[i])];
    check(VecRestoreArray(b_, &v), "VecRestoreArray");
    check(KSPSolve(ksp_, b_, x_), "KSPSolve");
    // The converged reason and the iterations are the same on every rank (collective norms).
    KSPConvergedReason reason;
    check(KSPGetConvergedReason(ksp_, &reason), "KSPGetConvergedReason");
    check(KSPGetIterationNumber(ksp_, &n_iterations_), "KSPGetIterationNumber");
    if (reason < 0) {
      PetscReal residual = 0;
      KSPGetResidualNorm(ksp_, &residual);
      throw DivergenceError("the Krylov solver did not converge (" + std::string(KSPConvergedReasons[reason]) +
                                " after " + std::to_string(n_iterations_) + " iterations, residual norm " +
                                std::to_string(residual) + ")",
                            where,
                            "raise fluid.petsc.max_iterations, choose another fluid.petsc.preconditioner, or "
                            "use linear_solver = \"umfpack\"");
    }
    Vec whole = x_;
    if (gather_) {
      check(VecScatterBegin(gather_, x_, x_all_, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
      check(VecScatterEnd(gather_, x_, x_all_, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
      whole = x_all_;
    }
    const int nd = dim_ + 1;
    x.resize(b.size());
    const PetscScalar* r = nullptr;
    check(VecGetArrayRead(whole, &r), "VecGetArrayRead");
    for (std::size_t i = 0; i < petsc_node_.size(); ++i)
      for (int d = 0; d < nd; ++d)
        x[i * std::size_t(nd) + std::size_t(d)] = r[std::size_t(petsc_node_[i]) * std::size_t(nd) + std::size_t(d)];
    check(VecRestoreArrayRead(whole, &r), "VecRestoreArrayRead");
  }

  std::string name() const override { return "petsc " + options_.ksp + "/" + options_.preconditioner; }
  int n_iterations() const override { return static_cast<int>(n_iterations_); }

 private:
  void destroy_system() {
    VecScatterDestroy(&gather_);
    VecDestroy(&x_all_);
    VecDestroy(&x_);
    VecDestroy(&b_);
    MatDestroy(&a_);
  }

  // Every rank must hold the same mesh (each reads or meshes it): node count and a weighted sum of
  // the coordinates compared over the ranks.
  void check_same_mesh(const std::vector<double>& coordinates) const {
    double local[2] = {double(coordinates.size()), 0.0};
    for (std::size_t k = 0; k < coordinates.size(); ++k) local[1] += coordinates[k] * double(1 + k % 7);
    double low[2], high[2];
    check(MPI_Allreduce(local, low, 2, MPI_DOUBLE, MPI_MIN, PETSC_COMM_WORLD), "MPI_Allreduce");
    check(MPI_Allreduce(local, high, 2, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD), "MPI_Allreduce");
    if (low[0] != high[0] || low[1] != high[1])
      throw Error("the MPI ranks hold different fluid meshes (node counts " + number(low[0] / dim_) + " to " +
                      number(high[0] / dim_) + ")",
                  where, "every rank reads the mesh: give a .msh file that all ranks can read");
  }

  // PETSc's node numbering: the nodes of rank 0 (in the mesh's order), then those of rank 1, ...;
  // the identity on one rank.
  void number_nodes(int n_nodes) {
    if (!owner_.empty() && owner_.size() != std::size_t(n_nodes))
      throw Error(
          "the matrix has " + std::to_string(n_nodes) + " nodes, the partition " + std::to_string(owner_.size()),
          where);
    petsc_node_.resize(std::size_t(n_nodes));
    local_nodes_.clear();
    if (owner_.empty()) {
      std::iota(petsc_node_.begin(), petsc_node_.end(), 0);
      local_nodes_ = petsc_node_;
      return;
    }
    std::vector<int> next(std::size_t(n_ranks_) + 1, 0);
    for (int r : owner_) ++next[std::size_t(r) + 1];
    std::partial_sum(next.begin(), next.end(), next.begin());
    for (int i = 0; i < n_nodes; ++i) {
      const int r = owner_[std::size_t(i)];
      petsc_node_[std::size_t(i)] = next[std::size_t(r)]++;
      if (r == rank_) local_nodes_.push_back(i);
    }
  }

  // Rank 0's log: the rows each rank owns in the PETSc matrix.
  void report_distribution(PetscInt n_local_rows, int n_rows) const {
    std::vector<long> rows(std::size_t(n_ranks_), 0);
    const long mine = static_cast<long>(n_local_rows);
    check(MPI_Allgather(&mine, 1, MPI_LONG, rows.data(), 1, MPI_LONG, PETSC_COMM_WORLD), "MPI_Allgather");
    if (rank_ != 0) return;
    std::ostringstream line;
    line << "  fluid linear system (PETSc MPIAIJ, " << n_ranks_ << " MPI ranks): " << n_rows
         << " rows, owned per rank:";
    for (long r : rows) line << ' ' << r;
    log::info(line.str());
  }

  void set(const std::string& name, const std::string& value = {}) {
    std::string option = "-";
    option += prefix_;
    option += name;
    check(PetscOptionsSetValue(nullptr, option.c_str(), value.empty() ? nullptr : value.c_str()),
          "PetscOptionsSetValue");
  }

  // A slip node's velocity rows are "n . u = 0" and the tangential momentum equations, in rows
  // whose own diagonal entry can be zero (a wall normal to y puts n . u in the u_x row): fine for
  // pivoting LU, a zero pivot for ILU and Jacobi. Within each node, the velocity rows are reordered
  // (a row permutation: the solution is unchanged) to maximise the product of the |diagonal|
  // entries when the given order is more than a factor 2 from the best.
  void order_velocity_rows(const CsrMatrix& a) {
    const int nd = dim_ + 1;
    source_row_.resize(local_nodes_.size() * std::size_t(nd));
    auto entry = [&a](int row, int column) {
      const auto first = a.columns.begin() + a.row_offsets[std::size_t(row)];
      const auto last = a.columns.begin() + a.row_offsets[std::size_t(row) + 1];
      const auto it = std::lower_bound(first, last, column);
      return it != last && *it == column ? std::abs(a.values[std::size_t(it - a.columns.begin())]) : 0.0;
    };
    std::array<int, 3> order{}, best{};
    for (std::size_t ln = 0; ln < local_nodes_.size(); ++ln) {
      const int r0 = local_nodes_[ln] * nd;
      int* rows = &source_row_[ln * std::size_t(nd)];
      for (int c = 0; c < nd; ++c) rows[c] = r0 + c;
      double v[3][3];
      for (int r = 0; r < dim_; ++r)
        for (int c = 0; c < dim_; ++c) v[r][c] = entry(r0 + r, r0 + c);
      auto product = [&](const std::array<int, 3>& p) {
        double x = 1;
        for (int c = 0; c < dim_; ++c) x *= v[p[std::size_t(c)]][c];  // row p[c] placed at position c
        return x;
      };
      for (int c = 0; c < 3; ++c) order[std::size_t(c)] = c;
      const double given = product(order);
      double best_product = given;
      best = order;
      do {
        const double x = product(order);
        if (x > best_product) best_product = x, best = order;
      } while (std::next_permutation(order.begin(), order.begin() + dim_));
      if (best_product > 2 * given)
        for (int c = 0; c < dim_; ++c) rows[c] = r0 + best[std::size_t(c)];
    }
  }

  // The case's keys as PETSc options under this solver's prefix; fluid.petsc.options come after
  // and override them.
  void set_default_options() {
    set("ksp_type", options_.ksp);
    set("ksp_rtol", number(options_.relative_tolerance));
    set("ksp_atol", number(options_.absolute_tolerance));
    set("ksp_max_it", std::to_string(options_.max_iterations));
    set("ksp_gmres_restart", std::to_string(options_.restart));
    // Right preconditioning: the tolerances then bound the true residual, not the preconditioned one.
    if (options_.ksp == "gmres" || options_.ksp == "fgmres" || options_.ksp == "bcgs") set("ksp_pc_side", "right");
    const std::string& pc = options_.preconditioner;
    const std::string amg = PetscDefined(HAVE_HYPRE) ? "hypre" : "gamg";
    // PETSc's ILU factorises a sequential matrix only: on several ranks it runs in block Jacobi,
    // one ILU(0) per rank's diagonal block.
    const bool parallel = n_ranks_ > 1;
    if (pc == "fieldsplit") {
      const std::string velocity = dim_ == 2 ? "0,1" : "0,1,2";
      set("pc_type", "fieldsplit");
      set("pc_fieldsplit_block_size", std::to_string(dim_ + 1));
      set("pc_fieldsplit_0_fields", velocity);
      set("pc_fieldsplit_1_fields", std::to_string(dim_));
      set("pc_fieldsplit_type", "schur");
      set("pc_fieldsplit_schur_fact_type", "lower");
      set("pc_fieldsplit_schur_precondition", "selfp");
      for (const char* split : {"fieldsplit_0_", "fieldsplit_1_"}) {
        set(std::string(split) + "ksp_type", "preonly");
        set(std::string(split) + "pc_type", amg);
      }
    } else if (pc == "gamg") {
      // Smoothed-aggregation multigrid on the whole system, aggregating nodes (block size dim + 1).
      // The default Chebyshev/Jacobi smoother diverges on this indefinite system; two Richardson
      // sweeps of ILU(0) per level keep the preconditioner linear (plain GMRES) and converge in a
      // number of iterations independent of the mesh size (docs/performance.md).
      set("pc_type", "gamg");
      set("mg_levels_ksp_type", "richardson");
      set("mg_levels_ksp_max_it", "2");
      if (parallel) {
        set("mg_levels_pc_type", "bjacobi");
        set("mg_levels_sub_pc_type", "ilu");
      } else {
        set("mg_levels_pc_type", "ilu");
      }
    } else if (pc == "ilu" && parallel) {
      set("pc_type", "bjacobi");
      set("sub_pc_type", "ilu");
    } else {
      set("pc_type", pc);  // ilu, jacobi, none: PETSc's own names
    }
  }

  LinearSolverOptions options_;
  int dim_;
  int rank_ = 0, n_ranks_ = 1;
  std::string prefix_;
  KSP ksp_ = nullptr;
  Mat a_ = nullptr;
  Vec x_ = nullptr, b_ = nullptr;
  VecScatter gather_ = nullptr;  // x_ to x_all_ (the whole solution on every rank), several ranks only
  Vec x_all_ = nullptr;
  std::vector<int> owner_;              // rank per node (empty: one rank)
  std::vector<int> petsc_node_;         // PETSc's index of each node of the mesh
  std::vector<int> local_nodes_;        // this rank's nodes in PETSc's order
  PetscInt row_start_ = 0;              // PETSc's index of this rank's first row
  std::vector<int> node_start_;         // per local node: start in node_columns_ and value_order_
  std::vector<PetscInt> node_columns_;  // the PETSc columns of the node's rows, sorted
  std::vector<int> value_order_;        // their positions in the fluid matrix's row
  std::vector<PetscScalar> values_;
  std::vector<int> source_row_;  // local PETSc row i holds row source_row_[i] of the fluid's matrix
  int n_rows_ = -1, n_nonzeros_ = -1;
  PetscInt n_iterations_ = 0;
};

}  // namespace

std::unique_ptr<LinearSolver> make_petsc_solver(const LinearSolverOptions& options, int dim) {
  return std::make_unique<PetscSolver>(options, dim);
}

bool petsc_built() { return true; }

void start_mpi_if_launched() {
  if (launched_ranks() > 1) PetscRuntime::instance();
}

void note_step_done() {
  if (PetscRuntime::started()) PetscRuntime::instance().note_time();
}

int mpi_rank() { return PetscRuntime::started() ? PetscRuntime::instance().rank() : 0; }
int mpi_size() { return PetscRuntime::started() ? PetscRuntime::instance().size() : 1; }

bool all_ranks_failed(const std::string& message, int exit_code, double timeout_seconds) {
  if (mpi_size() == 1) return true;
  PetscRuntime& runtime = PetscRuntime::instance();
  const double wait_seconds = runtime.error_wait_seconds(timeout_seconds);
  int one = 1, n_failed = 0;
  MPI_Request request;
  MPI_Iallreduce(&one, &n_failed, 1, MPI_INT, MPI_SUM, runtime.error_communicator(), &request);
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    int done = 0;
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return true;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > wait_seconds) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::cerr << "\ngrainflow (MPI rank " << runtime.rank() << " of " << runtime.size() << "): " << message
            << "\n(the other ranks did not fail within " << wait_seconds << " s: aborting the MPI job)\n"
            << std::flush;
  MPI_Abort(PETSC_COMM_WORLD, exit_code);
  return false;
}

}  // namespace grainflow::fluid
