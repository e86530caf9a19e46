#include "grainflow/fluid/linear_solver.hpp"

#include <umfpack.h>

#include <algorithm>
#include <cmath>

#include "grainflow/core/error.hpp"
#include "grainflow/fluid/petsc_solver.hpp"

namespace grainflow::fluid {

namespace {
std::string umfpack_status(int status) {
  switch (status) {
    case UMFPACK_WARNING_singular_matrix:
      return "singular matrix";
    case UMFPACK_ERROR_out_of_memory:
      return "out of memory";
    case UMFPACK_ERROR_invalid_matrix:
      return "invalid matrix";
    default:
      return "UMFPACK status " + std::to_string(status);
  }
}
}  // namespace

UmfpackSolver::UmfpackSolver() : control_(UMFPACK_CONTROL), info_(UMFPACK_INFO) {
  umfpack_di_defaults(control_.data());
  // The pattern is structurally symmetric (block (u, p) couplings between neighbouring nodes): the
  // symmetric strategy (AMD on A + A^T, diagonal pivots preferred) fills in far less than the default.
  control_[UMFPACK_STRATEGY] = UMFPACK_STRATEGY_SYMMETRIC;
  control_[UMFPACK_ORDERING] = UMFPACK_ORDERING_METIS;
  // As a preconditioner the factorisation is applied as it is: refinement against the current matrix
  // would make it depend on the right-hand side (no longer a fixed linear operator for GMRES).
  preconditioner_control_ = control_;
  preconditioner_control_[UMFPACK_IRSTEP] = 0;
}

UmfpackSolver::~UmfpackSolver() {
  free_numeric();
  free_symbolic();
}

void UmfpackSolver::free_symbolic() {
  if (symbolic_) umfpack_di_free_symbolic(&symbolic_);
  symbolic_ = nullptr;
}

void UmfpackSolver::free_numeric() {
  if (numeric_) umfpack_di_free_numeric(&numeric_);
  numeric_ = nullptr;
}

void UmfpackSolver::analyse(const CsrMatrix& a) {
  free_numeric();
  free_symbolic();
  const int status = umfpack_di_symbolic(a.n_rows, a.n_rows, a.row_offsets.data(), a.columns.data(), a.values.data(),
                                         &symbolic_, control_.data(), info_.data());
  if (status != UMFPACK_OK)
    throw Error("symbolic factorisation failed: " + umfpack_status(status), "fluid linear solver");
  analysed_rows_ = a.n_rows;
  analysed_nonzeros_ = a.n_nonzeros();
}

void UmfpackSolver::factorise(const CsrMatrix& a) {
  const bool same_pattern = a.n_rows == analysed_rows_ && a.n_nonzeros() == analysed_nonzeros_;
  if (!same_pattern) reset_backoff();  // a new system: what failed on the old one says nothing
  if (reuse_.enabled && numeric_ && !refresh_ && same_pattern && direct_left_ == 0) {
    matrix_ = &a;  // keep it: solve() corrects by GMRES
    stale_ = true;
    return;
  }
  if (direct_left_ > 0) {
    --direct_left_;
    ++n_backoff_solves_;
  }
  factorise_now(a);
}

void UmfpackSolver::refresh_factorisation() {
  refresh_ = true;
  reset_backoff();
}

void UmfpackSolver::reset_backoff() {
  failures_in_a_row_ = direct_left_ = 0;
  backoff_length_ = reuse_.backoff_first;
}

void UmfpackSolver::note_reuse(bool converged) {
  if (converged) {
    reset_backoff();
    return;
  }
  if (reuse_.backoff_after < 1 || ++failures_in_a_row_ < reuse_.backoff_after) return;
  ++n_backoffs_;
  direct_left_ = backoff_length_;
  backoff_length_ = std::min(2 * backoff_length_, reuse_.backoff_max);
  // The solve after this back-off is a probe: if it fails as well, the next back-off starts at once.
  failures_in_a_row_ = reuse_.backoff_after - 1;
}

void UmfpackSolver::factorise_now(const CsrMatrix& a) {
  if (!symbolic_ || a.n_rows != analysed_rows_ || a.n_nonzeros() != analysed_nonzeros_) analyse(a);
  free_numeric();
  const int status = umfpack_di_numeric(a.row_offsets.data(), a.columns.data(), a.values.data(), symbolic_, &numeric_,
                                        control_.data(), info_.data());
  if (status == UMFPACK_WARNING_singular_matrix)
    throw DivergenceError(
        "the fluid matrix is singular", "fluid linear solver",
        "check the boundary conditions: is the pressure fixed (open boundary) and every velocity defined?");
  if (status != UMFPACK_OK)
    throw Error("numeric factorisation failed: " + umfpack_status(status), "fluid linear solver");
  matrix_ = &a;
  flops_ = info_[UMFPACK_FLOPS];
  ++n_factorisations_;
  stale_ = refresh_ = false;
}

void UmfpackSolver::solve(const std::vector<double>& b, std::vector<double>& x) {
  if (!numeric_ || !matrix_) throw Error("solve before factorise", "fluid linear solver");
  if (!stale_) {
    solve_direct(b, x);
    n_iterations_ = 1;
    return;
  }
  if (solve_by_gmres(b, x)) {
    // A factorisation that needed more than half the iterations is replaced before it fails.
    if (2 * n_iterations_ > reuse_.max_iterations) refresh_ = true;
    note_reuse(true);
    return;
  }
  const int spent = n_iterations_;
  factorise_now(*matrix_);
  solve_direct(b, x);
  n_iterations_ = spent + 1;
  note_reuse(false);
}

void UmfpackSolver::solve_direct(const std::vector<double>& b, std::vector<double>& x) {
  x.resize(b.size());
  const CsrMatrix& a = *matrix_;
  // The factorised matrix is A^T (CSR read as CSC): solve (A^T)^T x = b.
  const int status = umfpack_di_solve(UMFPACK_At, a.row_offsets.data(), a.columns.data(), a.values.data(), x.data(),
                                      b.data(), numeric_, control_.data(), info_.data());
  if (status != UMFPACK_OK)
    throw DivergenceError("linear solve failed: " + umfpack_status(status), "fluid linear solver");
}

void UmfpackSolver::set_factorisation_reuse(const FactorisationReuse& reuse) {
  if (reuse.enabled && !(reuse.relative_tolerance > 0 && reuse.relative_tolerance < 1))
    throw Error("the factorisation reuse's relative tolerance must lie in (0, 1)", "fluid linear solver");
  if (reuse.enabled && reuse.max_iterations < 1)
    throw Error("the factorisation reuse needs at least one GMRES iteration", "fluid linear solver");
  if (reuse.enabled && reuse.backoff_after > 0 &&
      !(reuse.backoff_first >= 1 && reuse.backoff_max >= reuse.backoff_first))
    throw Error("the factorisation reuse's back-off needs 1 <= backoff_first <= backoff_max", "fluid linear solver");
  reuse_ = reuse;
  refresh_factorisation();
}

namespace {
double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

// y = A x
void multiply(const CsrMatrix& a, const std::vector<double>& x, std::vector<double>& y) {
  y.resize(x.size());
  for (int i = 0; i < a.n_rows; ++i) {
    double s = 0;
    for (int k = a.row_offsets[i]; k < a.row_offsets[i + 1]; ++k) s += a.values[k] * x[a.columns[k]];
    y[i] = s;
  }
}

// r = b - A x
void residual(const CsrMatrix& a, const std::vector<double>& b, const std::vector<double>& x, std::vector<double>& r) {
  multiply(a, x, r);
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = b[i] - r[i];
}
}  // namespace

// Restarted GMRES with right preconditioning, x = M^-1 y (Saad 2003, "Iterative methods for sparse
// linear systems", 2nd ed., Algorithm 9.5, with modified Gram-Schmidt and Givens rotations): the
// residual it minimises is the true one, b - A x, so the tolerance is checked on what the fluid
// solver gets; each cycle ends with the residual recomputed from x. Eigen's unsupported GMRES is
// preconditioned on the left (it would stop on M^-1 (b - A x)). Serial sums in a fixed order:
// the same inputs give the same bits.
bool UmfpackSolver::solve_by_gmres(const std::vector<double>& b, std::vector<double>& x) {
  const CsrMatrix& a = *matrix_;
  const std::size_t n = b.size();
  const int m = reuse_.max_iterations;
  x.assign(n, 0.0);
  n_iterations_ = 0;
  const double target = reuse_.relative_tolerance * std::sqrt(dot(b, b));
  if (!std::isfinite(target)) return false;
  basis_.resize(static_cast<std::size_t>(m) + 1);
  preconditioned_.resize(static_cast<std::size_t>(m));
  std::vector<double> r = b, h(static_cast<std::size_t>((m + 1) * m)), g(static_cast<std::size_t>(m) + 1),
                      cs(static_cast<std::size_t>(m)), sn(static_cast<std::size_t>(m)), y;
  auto H = [&](int i, int j) -> double& { return h[static_cast<std::size_t>(j * (m + 1) + i)]; };
  const double initial = std::sqrt(dot(r, r));
  double beta = initial;
  while (true) {
    if (beta <= target) return true;
    if (n_iterations_ >= m || !std::isfinite(beta)) return false;
    auto& v0 = basis_[0];
    v0.resize(n);
    for (std::size_t i = 0; i < n; ++i) v0[i] = r[i] / beta;
    std::fill(g.begin(), g.end(), 0.0);
    g[0] = beta;
    int k = 0;  // Krylov vectors of this cycle
    bool stalled = false;
    while (n_iterations_ < m) {
      auto& z = preconditioned_[static_cast<std::size_t>(k)];
      z.resize(n);
      const int status = umfpack_di_solve(UMFPACK_At, a.row_offsets.data(), a.columns.data(), a.values.data(), z.data(),
                                          basis_[static_cast<std::size_t>(k)].data(), numeric_,
                                          preconditioner_control_.data(), info_.data());
      if (status != UMFPACK_OK) return false;
      auto& w = basis_[static_cast<std::size_t>(k) + 1];
      multiply(a, z, w);
      for (int j = 0; j <= k; ++j) {
        const auto& vj = basis_[static_cast<std::size_t>(j)];
        H(j, k) = dot(w, vj);
        for (std::size_t i = 0; i < n; ++i) w[i] -= H(j, k) * vj[i];
      }
      H(k + 1, k) = std::sqrt(dot(w, w));
      if (H(k + 1, k) > 0)
        for (double& wi : w) wi /= H(k + 1, k);
      for (int j = 0; j < k; ++j) {  // the earlier rotations on the new column
        const double t = cs[j] * H(j, k) + sn[j] * H(j + 1, k);
        H(j + 1, k) = -sn[j] * H(j, k) + cs[j] * H(j + 1, k);
        H(j, k) = t;
      }
      const double d = std::hypot(H(k, k), H(k + 1, k));
      if (!(d > 0)) return false;  // A M^-1 singular on the Krylov space, or NaN
      cs[k] = H(k, k) / d;
      sn[k] = H(k + 1, k) / d;
      H(k, k) = d;
      H(k + 1, k) = 0;
      g[k + 1] = -sn[k] * g[k];
      g[k] = cs[k] * g[k];
      ++k;
      ++n_iterations_;
      const double estimate = std::abs(g[k]);
      if (!std::isfinite(estimate)) return false;
      if (estimate <= target) break;
      // Stalled: at the mean rate so far, the remaining iterations would not reach the target.
      if (n_iterations_ >= 2 &&
          estimate * std::pow(estimate / initial, double(m - n_iterations_) / n_iterations_) > target) {
        stalled = true;
        break;
      }
    }
    y.assign(static_cast<std::size_t>(k), 0.0);  // H y = g, upper triangular
    for (int i = k - 1; i >= 0; --i) {
      double s = g[i];
      for (int j = i + 1; j < k; ++j) s -= H(i, j) * y[j];
      y[i] = s / H(i, i);
    }
    for (int j = 0; j < k; ++j) {
      const auto& z = preconditioned_[static_cast<std::size_t>(j)];
      for (std::size_t i = 0; i < n; ++i) x[i] += y[j] * z[i];
    }
    residual(a, b, x, r);
    beta = std::sqrt(dot(r, r));
    if (stalled) return beta <= target;
  }
}

NodePartition LinearSolver::partition(const std::vector<double>&, const std::vector<int>&) { return {}; }

void LinearSolver::set_factorisation_reuse(const FactorisationReuse& reuse) {
  if (reuse.enabled)
    throw Error("the " + name() + " solver cannot reuse factorisations", "fluid.reuse_factorisation",
                "factorisation reuse works with linear_solver = \"umfpack\"");
}

std::unique_ptr<LinearSolver> make_default_linear_solver() { return std::make_unique<UmfpackSolver>(); }

std::unique_ptr<LinearSolver> make_linear_solver(const LinearSolverOptions& options, int dim) {
  if (options.solver == "umfpack" && mpi_size() > 1)
    throw Error("UMFPACK is a serial solver: it cannot solve on " + std::to_string(mpi_size()) + " MPI ranks",
                "fluid.linear_solver",
                "use linear_solver = \"petsc\" for an MPI run (only the PETSc solve is distributed), or run "
                "without mpirun");
  if (options.solver == "umfpack") return std::make_unique<UmfpackSolver>();
  if (options.solver == "petsc") return make_petsc_solver(options, dim);
  throw Error("unknown linear solver \"" + options.solver + "\"", "fluid.linear_solver", "use umfpack or petsc");
}

bool petsc_available() { return petsc_built(); }

}  // namespace grainflow::fluid
