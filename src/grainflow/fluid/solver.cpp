#include "grainflow/fluid/solver.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <istream>
#include <numeric>
#include <ostream>
#include <utility>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/fluid/boundary_setup.hpp"

namespace grainflow::fluid {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Degree-2 quadrature on the reference simplex: barycentric points, weights summing to 1.
template <int dim>
struct Quadrature;
template <>
struct Quadrature<2> {
  static constexpr int n = 3;
  static constexpr double a = 2.0 / 3.0, b = 1.0 / 6.0;
  static constexpr double points[3][3] = {{a, b, b}, {b, a, b}, {b, b, a}};
  static constexpr double weight = 1.0 / 3.0;
};
template <>
struct Quadrature<3> {
  static constexpr int n = 4;
  static constexpr double a = 0.5854101966249685, b = 0.1381966011250105;
  static constexpr double points[4][4] = {{a, b, b, b}, {b, a, b, b}, {b, b, a, b}, {b, b, b, a}};
  static constexpr double weight = 0.25;
};

constexpr std::uint64_t restart_magic = 0x31444c4655464752ULL;  // "RGFUFLD1"

}  // namespace

template <int dim>
struct Solver<dim>::Impl {
  static constexpr int nn = dim + 1;  // nodes per element
  static constexpr int nd = dim + 1;  // dofs per node (u_0..u_{dim-1}, p)
  // Precomputed geometry.
  std::vector<Eigen::Matrix<double, nn, dim>> grad;  // row a: grad N_a
  std::vector<double> measure, size;                 // |e|, h (diameter of the equal-measure ball)
  std::vector<double> lumped_volume;                 // per node
  // Sparsity and assembly maps.
  std::vector<std::vector<int>> node_neighbours;
  std::vector<int> self_index;                    // position of node i in its own neighbour list
  std::vector<std::array<int, nn * nn>> offsets;  // index of node b in the neighbour list of node a
  static constexpr int chunk_size = 256;          // elements per assembly chunk
  std::vector<std::vector<int>> colours;          // chunk indices per colour
  // Distributed solve (LinearSolver::partition): this rank's nodes, whose rows it assembles and
  // constrains, and the elements it assembles (those touching one of its nodes; all when serial).
  // Chunk k holds elements[k * chunk_size ...].
  NodePartition partition;
  std::vector<char> owned;
  std::vector<int> elements;
  CsrMatrix matrix;
  std::vector<double> rhs, solution;
  bool ready = false;
  // Boundary conditions, resolved per node.
  enum Kind : char { free_node, dirichlet, slip };
  std::vector<char> kind;
  std::vector<const BoundaryCondition<dim>*> dirichlet_condition;
  std::vector<Eigen::Matrix<double, dim, dim>> slip_frame;  // columns: normals first, then tangents
  std::vector<int> slip_n_normals;
  bool pressure_fixed = false;
  int pressure_pin = 0;
  // Periodic images: source_of[i] >= 0 for an image node; its rows are added to the source's rows
  // (image_positions maps the image's neighbour k to the position in the source's neighbour list).
  std::vector<int> source_of;
  std::vector<int> images;
  std::vector<std::vector<int>> image_positions;
  std::vector<int> source_index_in_image;
  // Momentum rows of boundary nodes before the boundary conditions replace them (reactions).
  std::vector<int> reaction_nodes;  // sorted
  std::vector<double> reaction_values, reaction_rhs;
  std::vector<int> reaction_start;     // per reaction node: start in reaction_values (no rows if not owned)
  std::vector<double> reaction_force;  // per reaction node, dim: the residual of its rows at the last solve
  // The pressure on the walls' solid share (docs/coupling.md "How momentum is exchanged"): the facets of the wall,
  // velocity and slip boundaries (on the mesh's boundary, each once), and per reaction node, dim, int p_h phi_h N_i n
  // over them at the last solve (phi = 1 - eps); all zero where phi = 0 at every node of those facets
  // (solid_pressure_any).
  std::vector<int> solid_pressure_facets;
  std::vector<double> solid_pressure;
  bool solid_pressure_any = false;
  // The facets of the slip boundaries (on the mesh's boundary, each once), whose pressure boundary term goes back on
  // their nodes' tangential rows (apply_boundary_conditions).
  std::vector<int> slip_facets;
  // The facets of the open boundaries, each once, with the condition whose traction and backflow term they carry
  // (assemble_system): a facet under two open names (two physical groups) is one piece of boundary.
  std::vector<int> open_facets;
  std::vector<const BoundaryCondition<dim>*> open_condition;

  int row(int node, int c) const { return node * nd + c; }
  int diagonal_position(int node, int c_row, int c_col) const {
    return matrix.row_offsets[row(node, c_row)] + self_index[node] * nd + c_col;
  }
};

template <int dim>
Solver<dim>::Solver(const mesh::Mesh<dim>& mesh, Parameters<dim> parameters,
                    std::unique_ptr<LinearSolver> linear_solver)
    : mesh_(&mesh),
      parameters_(std::move(parameters)),
      linear_solver_(std::move(linear_solver)),
      impl_(std::make_unique<Impl>()) {
  if (!(parameters_.density > 0))
    throw Error("density must be positive, got " + std::to_string(parameters_.density), "fluid.density");
  if (!(parameters_.viscosity > 0))
    throw Error("viscosity must be positive, got " + std::to_string(parameters_.viscosity), "fluid.viscosity");
  if (parameters_.max_iterations < 1) throw Error("max_iterations must be at least 1", "fluid.max_iterations");
  if (!linear_solver_) throw Error("no linear solver given", "fluid::Solver");
  if (parameters_.reuse_factorisation && linear_solver_->reuses_factorisations()) {
    if (parameters_.reuse_max_iterations < 1)
      throw Error("reuse_max_iterations must be at least 1", "fluid.reuse_max_iterations");
    linear_solver_->set_factorisation_reuse({.enabled = true,
                                             .relative_tolerance = parameters_.reuse_tolerance,
                                             .max_iterations = parameters_.reuse_max_iterations,
                                             .backoff_after = parameters_.reuse_backoff_after,
                                             .backoff_first = parameters_.reuse_backoff_first,
                                             .backoff_max = parameters_.reuse_backoff_max});
  }
  if (mesh.n_simplices() == 0) throw Error("the mesh has no elements", "fluid::Solver");
  const std::size_t n = static_cast<std::size_t>(mesh.n_nodes());
  u_.assign(n * dim, 0.0);
  p_.assign(n, 0.0);
  eps_.assign(n, 1.0);
  solid_flux_.assign(n * dim, 0.0);
  gamma_.assign(n, 0.0);
  drag_velocity_.assign(n * dim, 0.0);
}

template <int dim>
Solver<dim>::~Solver() = default;

// ---- boundary conditions and fields -------------------------------------------------------------

template <int dim>
void Solver<dim>::set_wall(const std::string& name) {
  mesh_->physical_tag(name);
  conditions_[name] = {BoundaryType::wall, {}, 0.0};
  impl_->ready = false;
}

template <int dim>
void Solver<dim>::set_slip(const std::string& name) {
  mesh_->physical_tag(name);
  conditions_[name] = {BoundaryType::slip, {}, 0.0};
  impl_->ready = false;
}

template <int dim>
void Solver<dim>::set_velocity(const std::string& name, const Point& u) {
  set_velocity(name, [u](const Point&, double) { return u; });
  conditions_[name].zero_velocity = (u.array() == 0.0).all();  // a wall agrees with it (check_facet_clashes)
}

template <int dim>
void Solver<dim>::set_velocity(const std::string& name, VectorFunction u) {
  mesh_->physical_tag(name);
  conditions_[name] = {BoundaryType::velocity, std::move(u), 0.0};
  impl_->ready = false;
}

template <int dim>
void Solver<dim>::set_open(const std::string& name, double pressure) {
  mesh_->physical_tag(name);
  conditions_[name] = {BoundaryType::open, {}, pressure};
  impl_->ready = false;
}

template <int dim>
void Solver<dim>::set_backflow_stabilisation(const std::string& name, double beta) {
  const auto it = conditions_.find(name);
  if (it == conditions_.end() || it->second.type != BoundaryType::open)
    throw Error("backflow stabilisation on \"" + name + "\", which is not an open boundary",
                "fluid::Solver::set_backflow_stabilisation", "call set_open first");
  if (!(beta >= 0) || !std::isfinite(beta))
    throw Error("backflow stabilisation must be a finite number >= 0, got " + std::to_string(beta),
                "fluid::Solver::set_backflow_stabilisation", "use 0 (none) to 1; 1/2 already makes backflow stable");
  it->second.backflow = beta;
}

template <int dim>
void Solver<dim>::set_periodic(const std::string& source, const std::string& image, const Point& offset) {
  mesh_->physical_tag(source);
  mesh_->physical_tag(image);
  periodic_.push_back({source, image, offset});
  impl_->ready = false;
}

template <int dim>
void Solver<dim>::set_porosity(std::vector<double> eps) {
  if (eps.size() != eps_.size())
    throw Error("porosity has " + std::to_string(eps.size()) + " values for " + std::to_string(eps_.size()) + " nodes",
                "fluid porosity");
  for (std::size_t i = 0; i < eps.size(); ++i)
    if (!(eps[i] > 0.0 && eps[i] <= 1.0))
      throw Error("porosity " + std::to_string(eps[i]) + " outside (0, 1]",
                  "fluid porosity at node " + std::to_string(i),
                  "the fluid volume fraction must be positive and at most one");
  eps_ = std::move(eps);
}

template <int dim>
void Solver<dim>::set_porosity(const std::function<double(const Point&)>& eps) {
  std::vector<double> v(eps_.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = eps(mesh_->nodes()[i]);
  set_porosity(std::move(v));
}

template <int dim>
void Solver<dim>::set_solid_flux(std::vector<double> phi_v) {
  if (phi_v.size() != solid_flux_.size()) throw Error("solid flux needs dim values per node", "fluid solid flux");
  solid_flux_ = std::move(phi_v);
}

template <int dim>
void Solver<dim>::set_pressure_coupling(std::vector<double> kappa) {
  if (!kappa.empty() && kappa.size() != eps_.size())
    throw Error("pressure coupling needs one coefficient per node", "fluid pressure coupling");
  for (std::size_t i = 0; i < kappa.size(); ++i)
    if (!(kappa[i] >= 0.0))
      throw Error("negative pressure coupling coefficient", "fluid pressure coupling at node " + std::to_string(i));
  pressure_coupling_ = std::move(kappa);
}

template <int dim>
void Solver<dim>::set_drag(std::vector<double> gamma, std::vector<double> solid_velocity, DragAssembly assembly) {
  if (gamma.size() != gamma_.size() || solid_velocity.size() != drag_velocity_.size())
    throw Error("drag needs one coefficient and dim velocity components per node", "fluid drag");
  for (std::size_t i = 0; i < gamma.size(); ++i)
    if (!(gamma[i] >= 0.0))
      throw Error(std::isnan(gamma[i]) ? "drag coefficient is NaN" : "negative drag coefficient",
                  "fluid drag at node " + std::to_string(i));
  gamma_ = std::move(gamma);
  drag_velocity_ = std::move(solid_velocity);
  drag_assembly_ = assembly;
}

template <int dim>
typename Solver<dim>::Point Solver<dim>::drag_source() const {
  // The same rules as assemble_system: the vertex rule (lumped) or the element quadrature.
  using Q = Quadrature<dim>;
  const auto& mesh = *mesh_;
  Point total = Point::Zero();
  for (int e = 0; e < mesh.n_simplices(); ++e) {
    const auto& s = mesh.simplices()[static_cast<std::size_t>(e)];
    const double measure = mesh.measure(e);
    if (drag_assembly_ == DragAssembly::lumped) {
      for (int i : s)
        for (int k = 0; k < dim; ++k)
          total[k] +=
              measure / (dim + 1) * gamma_[static_cast<std::size_t>(i)] *
              (drag_velocity_[static_cast<std::size_t>(dim * i + k)] - u_[static_cast<std::size_t>(dim * i + k)]);
      continue;
    }
    for (int q = 0; q < Q::n; ++q) {
      double gq = 0.0;
      Point vq = Point::Zero(), uq = Point::Zero();
      for (int a = 0; a <= dim; ++a) {
        const auto i = static_cast<std::size_t>(s[static_cast<std::size_t>(a)]);
        const double N = Q::points[q][a];
        gq += N * gamma_[i];
        for (int k = 0; k < dim; ++k) {
          vq[k] += N * drag_velocity_[dim * i + static_cast<std::size_t>(k)];
          uq[k] += N * u_[dim * i + static_cast<std::size_t>(k)];
        }
      }
      total += Q::weight * measure * gq * (vq - uq);
    }
  }
  return total;
}

template <int dim>
void Solver<dim>::set_drag(const std::function<double(const Point&)>& gamma,
                           const std::function<Point(const Point&)>& v) {
  std::vector<double> g(gamma_.size()), w(drag_velocity_.size());
  for (std::size_t i = 0; i < g.size(); ++i) {
    g[i] = gamma(mesh_->nodes()[i]);
    const Point vi = v(mesh_->nodes()[i]);
    for (int k = 0; k < dim; ++k) w[dim * i + k] = vi[k];
  }
  set_drag(std::move(g), std::move(w));
}

template <int dim>
void Solver<dim>::set_body_force_field(std::vector<double> f) {
  if (!f.empty() && f.size() != u_.size()) throw Error("body force needs dim values per node", "fluid body force");
  body_force_field_ = std::move(f);
}

template <int dim>
void Solver<dim>::set_velocity_field(const std::function<Point(const Point&)>& u) {
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const Point ui = u(mesh_->nodes()[i]);
    for (int k = 0; k < dim; ++k) u_[dim * i + k] = ui[k];
  }
  u_previous_.clear();  // a new initial state: BDF2 starts again with a backward-Euler step
}

template <int dim>
void Solver<dim>::set_state(std::vector<double> u, std::vector<double> p) {
  if (u.size() != u_.size() || (!p.empty() && p.size() != p_.size()))
    throw Error("state needs dim velocity values and one pressure per node", "fluid set_state");
  u_ = std::move(u);
  if (!p.empty()) p_ = std::move(p);
  u_previous_.clear();
}

template <int dim>
typename Solver<dim>::Point Solver<dim>::velocity_at_node(int i) const {
  Point v;
  for (int k = 0; k < dim; ++k) v[k] = u_[static_cast<std::size_t>(dim * i + k)];
  return v;
}

// ---- setup ------------------------------------------------------------------------------------

template <int dim>
std::vector<int> Solver<dim>::periodic_sources() const {
  const auto& mesh = *mesh_;
  const int n_nodes = mesh.n_nodes();
  const auto& x = mesh.nodes();
  // Periodic pairs: match image nodes to source nodes (hash of rounded coordinates), resolve chains
  // (corners of doubly periodic boxes).
  std::vector<int> source_of(static_cast<std::size_t>(n_nodes), -1);
  if (!periodic_.empty()) {
    double h_min = 1e300;  // the element sizes of setup (the diameter of the circle or ball of equal measure)
    for (int e = 0; e < mesh.n_simplices(); ++e) {
      const double measure = std::abs(mesh.measure(e));
      h_min = std::min(h_min, dim == 2 ? 2.0 * std::sqrt(measure / M_PI) : std::cbrt(6.0 * measure / M_PI));
    }
    const double cell = 1e-3 * h_min, tolerance = 1e-8 * h_min + 1e-12 * (mesh.upper() - mesh.lower()).norm();
    for (const auto& pair : periodic_) {
      std::map<std::array<long long, dim>, std::vector<int>> buckets;
      auto key = [&](const Point& y) {
        std::array<long long, dim> k;
        for (int d = 0; d < dim; ++d) k[d] = std::llround(y[d] / cell);
        return k;
      };
      for (int i : mesh.nodes_of(pair.source)) buckets[key(x[i] + pair.offset)].push_back(i);
      for (int i : mesh.nodes_of(pair.image)) {
        const auto k0 = key(x[i]);
        int match = -1;
        for (int c = 0; c < (dim == 2 ? 9 : 27) && match < 0; ++c) {
          auto k = k0;
          for (int d = 0, r = c; d < dim; ++d, r /= 3) k[d] += r % 3 - 1;
          const auto it = buckets.find(k);
          if (it == buckets.end()) continue;
          for (int j : it->second)
            if ((x[j] + pair.offset - x[i]).norm() < tolerance) match = j;
        }
        if (match < 0)
          throw Error("periodic boundary '" + pair.image + "': node " + std::to_string(i) + " has no partner on '" +
                          pair.source + "'",
                      "fluid boundary conditions",
                      "the two boundaries must have matching nodes (x_image = x_source + offset)");
        if (match != i) source_of[i] = match;
      }
    }
    for (int i = 0; i < n_nodes; ++i) {  // resolve chains
      int j = source_of[i], guard = 0;
      while (j >= 0 && source_of[j] >= 0 && guard++ < 8) j = source_of[j];
      source_of[i] = j == i ? -1 : j;
    }
  }
  return source_of;
}

template <int dim>
void Solver<dim>::setup() {
  Impl& m = *impl_;
  constexpr int nn = Impl::nn, nd = Impl::nd;
  const auto& mesh = *mesh_;
  const int ne = mesh.n_simplices(), n_nodes = mesh.n_nodes();
  const auto& x = mesh.nodes();

  // Geometry: gradients of the barycentric basis, measures, element sizes, lumped nodal volumes.
  m.grad.resize(ne);
  m.measure.resize(ne);
  m.size.resize(ne);
  m.lumped_volume.assign(n_nodes, 0.0);
  for (int e = 0; e < ne; ++e) {
    const auto& s = mesh.simplices()[e];
    Eigen::Matrix<double, dim, dim> J;
    for (int k = 0; k < dim; ++k) J.col(k) = x[s[k + 1]] - x[s[0]];
    const Eigen::Matrix<double, dim, dim> Jinv = J.inverse();  // rows: grad lambda_1..dim
    for (int k = 0; k < dim; ++k) m.grad[e].row(k + 1) = Jinv.row(k);
    m.grad[e].row(0) = -Jinv.colwise().sum();
    m.measure[e] = std::abs(J.determinant()) / (dim == 2 ? 2.0 : 6.0);
    m.size[e] = dim == 2 ? 2.0 * std::sqrt(m.measure[e] / M_PI) : std::cbrt(6.0 * m.measure[e] / M_PI);
    for (int i : s) m.lumped_volume[i] += m.measure[e] / nn;
  }

  // Node graph and the block CSR pattern: every dof of node i couples to every dof of its neighbours.
  m.node_neighbours.assign(n_nodes, {});
  for (int i = 0; i < n_nodes; ++i) {
    auto& nb = m.node_neighbours[i];
    for (int k = mesh.node_element_offsets()[i]; k < mesh.node_element_offsets()[i + 1]; ++k)
      for (int j : mesh.simplices()[mesh.node_elements()[k]]) nb.push_back(j);
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  }
  // Periodic pairs: match image nodes to source nodes (hash of rounded coordinates), resolve chains
  // (corners of doubly periodic boxes), and widen the source rows by the image rows' columns.
  m.source_of = periodic_sources();
  m.images.clear();
  for (int i = 0; i < n_nodes; ++i)
    if (m.source_of[i] >= 0) m.images.push_back(i);
  for (int i : m.images) {
    auto& nb = m.node_neighbours[m.source_of[i]];
    nb.insert(nb.end(), m.node_neighbours[i].begin(), m.node_neighbours[i].end());
    m.node_neighbours[i].push_back(m.source_of[i]);
  }
  for (auto& nb : m.node_neighbours) {
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  }
  m.image_positions.assign(m.images.size(), {});
  m.source_index_in_image.assign(m.images.size(), 0);
  for (std::size_t r = 0; r < m.images.size(); ++r) {
    const int i = m.images[r];
    const auto& src = m.node_neighbours[m.source_of[i]];
    for (int j : m.node_neighbours[i])
      m.image_positions[r].push_back(static_cast<int>(std::lower_bound(src.begin(), src.end(), j) - src.begin()));
    const auto& nb = m.node_neighbours[i];
    m.source_index_in_image[r] = static_cast<int>(std::lower_bound(nb.begin(), nb.end(), m.source_of[i]) - nb.begin());
  }
  // Which nodes this rank owns (a distributed solver), and the elements it assembles: those with a
  // node of its own, so that every owned row is complete without exchanging contributions (the
  // elements along the partition's interfaces are computed by each rank touching them).
  {
    std::vector<double> coordinates(static_cast<std::size_t>(n_nodes) * dim);
    for (int i = 0; i < n_nodes; ++i)
      for (int d = 0; d < dim; ++d) coordinates[static_cast<std::size_t>(i) * dim + d] = x[i][d];
    m.partition = linear_solver_->partition(coordinates, m.source_of);
    if (!m.partition.owner.empty() && m.partition.owner.size() != static_cast<std::size_t>(n_nodes))
      throw Error("the linear solver's node partition has the wrong size", "fluid setup");
    m.owned.resize(n_nodes);
    for (int i = 0; i < n_nodes; ++i) m.owned[i] = m.partition.owns(i);
    m.elements.clear();
    for (int e = 0; e < ne; ++e) {
      bool mine = false;
      for (int i : mesh.simplices()[e]) mine = mine || m.owned[i];
      if (mine) m.elements.push_back(e);
    }
    if (m.partition.n_ranks > 1) {  // what each rank assembles, on rank 0's log
      std::vector<double> counts(static_cast<std::size_t>(2 * m.partition.n_ranks), 0.0);
      counts[static_cast<std::size_t>(2 * m.partition.rank)] = static_cast<double>(m.elements.size());
      counts[static_cast<std::size_t>(2 * m.partition.rank + 1)] =
          static_cast<double>(std::count(m.owned.begin(), m.owned.end(), char(1)));
      linear_solver_->sum_over_ranks(counts);
      std::string line = "  fluid assembly on " + std::to_string(m.partition.n_ranks) + " MPI ranks (of " +
                         std::to_string(ne) + " elements, " + std::to_string(n_nodes) + " nodes): elements, nodes";
      for (int r = 0; r < m.partition.n_ranks; ++r)
        line += (r ? "; " : " ") + std::to_string(static_cast<long>(counts[static_cast<std::size_t>(2 * r)])) + ", " +
                std::to_string(static_cast<long>(counts[static_cast<std::size_t>(2 * r + 1)]));
      if (m.partition.rank == 0) log::info(line);
    }
  }
  m.self_index.resize(n_nodes);
  CsrMatrix& a = m.matrix;
  a.n_rows = n_nodes * nd;
  a.row_offsets.assign(a.n_rows + 1, 0);
  for (int i = 0; i < n_nodes; ++i) {
    const auto& nb = m.node_neighbours[i];
    m.self_index[i] = static_cast<int>(std::lower_bound(nb.begin(), nb.end(), i) - nb.begin());
    if (m.owned[i])  // the rows of another rank's node stay empty
      for (int c = 0; c < nd; ++c) a.row_offsets[i * nd + c + 1] = static_cast<int>(nb.size()) * nd;
  }
  std::partial_sum(a.row_offsets.begin(), a.row_offsets.end(), a.row_offsets.begin());
  a.columns.resize(a.row_offsets.back());
  for (int i = 0; i < n_nodes; ++i)
    if (m.owned[i])
      for (int c = 0; c < nd; ++c) {
        int pos = a.row_offsets[i * nd + c];
        for (int j : m.node_neighbours[i])
          for (int d = 0; d < nd; ++d) a.columns[pos++] = j * nd + d;
      }
  a.values.assign(a.columns.size(), 0.0);
  m.rhs.assign(a.n_rows, 0.0);
  m.solution.assign(a.n_rows, 0.0);
  m.offsets.resize(ne);
  for (int e = 0; e < ne; ++e) {
    const auto& s = mesh.simplices()[e];
    for (int p = 0; p < nn; ++p)
      for (int q = 0; q < nn; ++q) {
        const auto& nb = m.node_neighbours[s[p]];
        m.offsets[e][p * nn + q] = static_cast<int>(std::lower_bound(nb.begin(), nb.end(), s[q]) - nb.begin());
      }
  }

  // Chunks of consecutive elements (meshes come with spatial locality), greedily coloured so that no
  // two chunks of one colour share a node: a colour assembles in parallel without atomics, each
  // chunk writes a compact part of the matrix (one colour does not stream the whole matrix, as
  // colouring single elements would), and the sums are independent of the thread count (exact
  // restarts).
  {
    const int n_elements = static_cast<int>(m.elements.size());
    const int n_chunks = (n_elements + Impl::chunk_size - 1) / Impl::chunk_size;
    std::vector<std::vector<std::uint64_t>> used(n_nodes);
    std::vector<int> colour(n_chunks), nodes;
    int n_colours = 0;
    for (int k = 0; k < n_chunks; ++k) {
      nodes.clear();
      for (int j = k * Impl::chunk_size; j < std::min(n_elements, (k + 1) * Impl::chunk_size); ++j)
        for (int i : mesh.simplices()[m.elements[j]]) nodes.push_back(i);
      std::sort(nodes.begin(), nodes.end());
      nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
      int c = 0;
      for (;; ++c) {
        const std::size_t w = static_cast<std::size_t>(c / 64);
        const std::uint64_t bit = std::uint64_t{1} << (c % 64);
        bool free = true;
        for (int i : nodes)
          if (used[i].size() > w && (used[i][w] & bit)) {
            free = false;
            break;
          }
        if (free) break;
      }
      for (int i : nodes) {
        const std::size_t w = static_cast<std::size_t>(c / 64);
        if (used[i].size() <= w) used[i].resize(w + 1, 0);
        used[i][w] |= std::uint64_t{1} << (c % 64);
      }
      colour[k] = c;
      n_colours = std::max(n_colours, c + 1);
    }
    m.colours.assign(n_colours, {});
    for (int k = 0; k < n_chunks; ++k) m.colours[colour[k]].push_back(k);
  }

  // Boundary conditions per node: wall > velocity > slip > open (priority where boundaries meet).
  m.kind.assign(n_nodes, Impl::free_node);
  m.dirichlet_condition.assign(n_nodes, nullptr);
  m.pressure_fixed = false;
  for (BoundaryType type : {BoundaryType::velocity, BoundaryType::wall})
    for (const auto& [name, bc] : conditions_)
      if (bc.type == type)
        for (int i : mesh.nodes_of(name)) {
          m.kind[i] = Impl::dirichlet;
          m.dirichlet_condition[i] = &bc;
        }
  for (const auto& [name, bc] : conditions_)
    if (bc.type == BoundaryType::open) m.pressure_fixed = true;
  // Slip: each node's normals and frame (boundary_setup.cpp, slip_frames).
  {
    std::vector<char> prescribed(n_nodes);
    for (int i = 0; i < n_nodes; ++i) prescribed[i] = m.kind[i] == Impl::dirichlet;
    detail::slip_frames<dim>(mesh, conditions_, m.source_of, prescribed, m.slip_frame, m.slip_n_normals);
    for (int i = 0; i < n_nodes; ++i)
      if (m.slip_n_normals[i] > 0) m.kind[i] = Impl::slip;
  }
  // Pressure: an open boundary fixes it; else pin one node and shift to zero mean after the solve.
  m.pressure_pin = 0;
  while (m.pressure_pin + 1 < n_nodes && m.source_of[m.pressure_pin] >= 0) ++m.pressure_pin;
  // Reaction rows: every node of a wall, velocity or slip boundary (the same list on every rank; the
  // rows are kept by the node's owner, the reactions summed over the ranks after the solve).
  m.reaction_nodes.clear();
  for (const auto& [name, bc] : conditions_)
    if (bc.type != BoundaryType::open)
      for (int i : mesh.nodes_of(name)) m.reaction_nodes.push_back(i);
  std::sort(m.reaction_nodes.begin(), m.reaction_nodes.end());
  m.reaction_nodes.erase(std::unique(m.reaction_nodes.begin(), m.reaction_nodes.end()), m.reaction_nodes.end());
  m.reaction_start.resize(m.reaction_nodes.size() + 1);
  m.reaction_start[0] = 0;
  for (std::size_t r = 0; r < m.reaction_nodes.size(); ++r) {
    const int i = m.reaction_nodes[r];
    m.reaction_start[r + 1] =
        m.reaction_start[r] + (m.owned[i] ? static_cast<int>(m.node_neighbours[i].size()) * nd * dim : 0);
  }
  m.reaction_values.assign(m.reaction_start.back(), 0.0);
  m.reaction_rhs.assign(m.reaction_nodes.size() * dim, 0.0);
  m.reaction_force.assign(m.reaction_nodes.size() * dim, 0.0);
  // Two conditions on one facet that contradict each other are refused (boundary_setup.cpp, check_facet_clashes).
  detail::check_facet_clashes<dim>(mesh, conditions_);
  const auto facet_indices = [](const std::vector<detail::ListedFacet<dim>>& listed) {
    std::vector<int> facets;
    for (const auto& l : listed) facets.push_back(l.facet);
    std::sort(facets.begin(), facets.end());
    return facets;
  };
  // The solid share's facets, each piece of wall once: a facet under two names (a gmsh entity in two physical groups
  // is listed once per group) counts once at its nodes, as their reactions do (WallPressure.AFacetUnderTwoNames*).
  // Their nodes are reaction nodes (nodes_of(name) above). A named facet inside the mesh (a baffle, elements on both
  // sides) has none: p_h and phi_h are continuous across it, its sides' parts cancel, and the grains' pressure force
  // holds no push from it (WallPressure.AWallInsideTheMesh*). The facets each once: detail::facets_once.
  m.solid_pressure_facets = facet_indices(detail::facets_once<dim>(
      mesh, conditions_, [](const BoundaryCondition<dim>& bc) { return bc.type != BoundaryType::open; }, true, {}));
  m.slip_facets = facet_indices(detail::facets_once<dim>(
      mesh, conditions_, [](const BoundaryCondition<dim>& bc) { return bc.type == BoundaryType::slip; }, true, {}));
  // The open facets, in the order of the names and then of the facets (the sums' order, so a run with no shared facet
  // is unchanged). A facet under two open names takes the first's condition, which must equal the other's
  // (OpenBoundary.AFacetUnderTwoOpenNames*; before, its traction and backflow term counted twice).
  const auto open = detail::facets_once<dim>(
      mesh, conditions_, [](const BoundaryCondition<dim>& bc) { return bc.type == BoundaryType::open; }, false,
      [&](const BoundaryCondition<dim>& a, const BoundaryCondition<dim>& b, int) {
        if (a.pressure == b.pressure && a.backflow == b.backflow) return;
        std::string which;  // each name with its condition (%g: a small pressure or a backflow factor as given)
        for (const auto* bc : {&a, &b})
          for (const auto& [name, c] : conditions_)
            if (&c == bc) {
              char text[96];
              std::snprintf(text, sizeof text, ": pressure %g Pa, backflow %g", bc->pressure, bc->backflow);
              which += (which.empty() ? "\"" : "; \"") + name + "\"" + text;
            }
        throw Error("a facet is under two open boundaries with different conditions (" + which + ")",
                    "fluid::Solver boundary conditions", "give both names the same open condition, or name it once");
      });
  m.open_facets.clear();
  m.open_condition.clear();
  for (const auto& l : open) {
    m.open_facets.push_back(l.facet);
    m.open_condition.push_back(l.condition);
  }
  m.solid_pressure.assign(m.reaction_nodes.size() * dim, 0.0);
  m.solid_pressure_any = false;
  m.ready = true;
}

// ---- assembly ---------------------------------------------------------------------------------

template <int dim>
void Solver<dim>::assemble_system(const std::vector<double>& advection, double dt, double t) {
  Impl& m = *impl_;
  constexpr int nn = Impl::nn, nd = Impl::nd, nl = nn * nd;
  using Q = Quadrature<dim>;
  const auto& mesh = *mesh_;
  const auto& par = parameters_;
  const double rho = par.density, mu = par.viscosity, nu = mu / rho;
  const bool steady = par.steady, stokes = par.stokes, newton = par.linearisation == Linearisation::newton && !stokes;
  const double inv_dt = steady ? 0.0 : 1.0 / dt;
  const bool porosity_change = par.solid_flux_from_porosity_change && !steady && !eps_previous_.empty();
  const bool bdf2 = bdf_[2] != 0.0;
  const bool lumped = drag_assembly_ == DragAssembly::lumped;
  std::fill(m.matrix.values.begin(), m.matrix.values.end(), 0.0);
  std::fill(m.rhs.begin(), m.rhs.end(), 0.0);
  double* values = m.matrix.values.data();
  double* rhs = m.rhs.data();
  const int* row_offsets = m.matrix.row_offsets.data();

  for (const auto& colour : m.colours) {
    const int n_chunks = static_cast<int>(colour.size());
    // Colours of few chunks run on one thread: a parallel region per colour costs a barrier, which
    // on a loaded machine (threads descheduled) costs more than a few thousand elements.
#pragma omp parallel for schedule(dynamic, 1) if (n_chunks >= 16)
    for (int idx = 0; idx < n_chunks; ++idx) {
      const int begin = colour[idx] * Impl::chunk_size;
      const int end = std::min(static_cast<int>(m.elements.size()), begin + Impl::chunk_size);
      for (int j = begin; j < end; ++j) {
        const int e = m.elements[j];
        const auto& s = mesh.simplices()[e];
        const auto& G = m.grad[e];
        // Gather nodal values.
        double eps[nn], gam[nn], mass_exchange[nn];  // mass_exchange: -(eps - eps_previous) / dt
        Eigen::Matrix<double, dim, nn> adv, uold, uprev, vd, fb;
        Point grad_eps = Point::Zero();
        double div_phiv = 0;
        for (int a = 0; a < nn; ++a) {
          const int i = s[a];
          eps[a] = eps_[i];
          gam[a] = gamma_[i];
          mass_exchange[a] = porosity_change ? -(eps_[i] - eps_previous_[i]) * inv_dt : 0.0;
          for (int k = 0; k < dim; ++k) {
            adv(k, a) = stokes ? 0.0 : advection[dim * i + k];
            uold(k, a) = u_[dim * i + k];
            uprev(k, a) = bdf2 ? u_previous_[dim * i + k] : 0.0;
            vd(k, a) = drag_velocity_[dim * i + k];
            fb(k, a) = body_force_field_.empty() ? 0.0 : body_force_field_[dim * i + k];
            div_phiv += solid_flux_[dim * i + k] * G(a, k);
          }
          grad_eps += eps[a] * G.row(a).transpose();
        }
        const Eigen::Matrix<double, dim, dim> grad_adv = adv * G;  // (c, d) = d a_c / d x_d
        // Stabilisation parameters from the element's centroid values.
        double eps_c = 0, gam_c = 0;
        for (int a = 0; a < nn; ++a) eps_c += eps[a] / nn, gam_c += gam[a] / nn;
        const double speed = (adv.rowwise().sum() / nn).norm();
        const double h = m.size[e];
        const double inv_tau2 = 4.0 * inv_dt * inv_dt + std::pow(2.0 * speed / h, 2) + std::pow(4.0 * nu / (h * h), 2) +
                                std::pow(gam_c / (rho * eps_c), 2);
        const double tau = 1.0 / std::sqrt(inv_tau2);
        const double tau_supg = par.supg && !stokes ? tau : 0.0;
        const double tau_pspg = par.pspg ? tau / rho : 0.0;
        const double tau_lsic = par.lsic ? rho * h * speed / 2.0 : 0.0;

        Eigen::Matrix<double, nl, nl> K = Eigen::Matrix<double, nl, nl>::Zero();
        Eigen::Matrix<double, nl, 1> F = Eigen::Matrix<double, nl, 1>::Zero();
        // Terms with constant gradients and a linear coefficient integrate exactly with the mean eps:
        // viscous (and its symmetric part) and the PSPG pressure Laplacian.
        {
          const Eigen::Matrix<double, nn, nn> GG = G * G.transpose();
          const double visc = mu * m.measure[e] * eps_c, pp = tau_pspg * m.measure[e] * eps_c;
          // Pressure coupling (set_pressure_coupling): + (grad q, kappa grad(p - p^n)), kappa linear.
          double kappa_c = 0.0;
          if (!pressure_coupling_.empty())
            for (int a = 0; a < nn; ++a) kappa_c += pressure_coupling_[s[a]] / nn;
          const double pk = kappa_c * m.measure[e];
          for (int a = 0; a < nn; ++a)
            for (int b = 0; b < nn; ++b) {
              K(a * nd + dim, b * nd + dim) += pk * GG(a, b);
              F(a * nd + dim) += pk * GG(a, b) * p_[s[b]];
            }
          for (int a = 0; a < nn; ++a)
            for (int b = 0; b < nn; ++b) {
              for (int c = 0; c < dim; ++c) K(a * nd + c, b * nd + c) += visc * GG(a, b);
              if (par.symmetric_stress)
                for (int c = 0; c < dim; ++c)
                  for (int d = 0; d < dim; ++d) K(a * nd + c, b * nd + d) += visc * G(a, d) * G(b, c);
              K(a * nd + dim, b * nd + dim) += pp * GG(a, b);
            }
        }
        for (int q = 0; q < Q::n; ++q) {
          const double w = Q::weight * m.measure[e];
          double N[nn];
          for (int a = 0; a < nn; ++a) N[a] = Q::points[q][a];
          double epsq = 0, gq = 0;
          Point aq = Point::Zero(), uoldq = Point::Zero(), uprevq = Point::Zero(), vdq = Point::Zero();
          for (int a = 0; a < nn; ++a) {
            epsq += N[a] * eps[a];
            gq += N[a] * gam[a];
            aq += N[a] * adv.col(a);
            uoldq += N[a] * uold.col(a);
            uprevq += N[a] * uprev.col(a);
            vdq += N[a] * vd.col(a);
          }
          if (lumped && gq > 0.0) {
            Point gvq = Point::Zero();
            for (int a = 0; a < nn; ++a) gvq += N[a] * gam[a] * vd.col(a);
            vdq = gvq / gq;
          }
          Point f = epsq * rho * par.gravity;
          if (!body_force_field_.empty())
            for (int a = 0; a < nn; ++a) f += N[a] * fb.col(a);
          double source = porosity_change ? 0.0 : -div_phiv;
          if (porosity_change)
            for (int a = 0; a < nn; ++a) source += N[a] * mass_exchange[a];
          if (body_force_ || mass_source_) {
            Point xq = Point::Zero();
            for (int a = 0; a < nn; ++a) xq += N[a] * mesh.nodes()[s[a]];
            if (body_force_) f += body_force_(xq, t);
            if (mass_source_) source += mass_source_(xq, t);
          }
          const double mass = rho * epsq * inv_dt * bdf_[0], conv = stokes ? 0.0 : rho * epsq;
          // Strong momentum residual, linear part L_b (per velocity component) and known part r0.
          double adv_grad[nn], L[nn];
          Eigen::Matrix<double, dim, nn> div_w;  // (c, a): div(eps N_a e_c)
          for (int a = 0; a < nn; ++a) {
            adv_grad[a] = aq.dot(G.row(a));
            L[a] = mass * N[a] + conv * adv_grad[a] + gq * N[a];
            div_w.col(a) = epsq * G.row(a).transpose() + N[a] * grad_eps;
          }
          const Point r0 = rho * epsq * inv_dt * (bdf_[1] * uoldq + bdf_[2] * uprevq) + gq * vdq + f;
          // Lumped drag (set_drag): the Galerkin drag goes on the vertices below; the strong residual of
          // SUPG/PSPG keeps gamma u and takes gamma v_d interpolated as one field.
          const Point r0_galerkin =
              (newton ? Point(r0 + conv * grad_adv * aq) : r0) - (lumped ? Point(gq * vdq) : Point::Zero());
          const double gq_galerkin = lumped ? 0.0 : gq;
          for (int a = 0; a < nn; ++a) {
            for (int b = 0; b < nn; ++b) {
              const double gal = (mass + gq_galerkin) * N[a] * N[b] + conv * N[a] * adv_grad[b];
              const double uu = w * (gal + tau_supg * adv_grad[a] * L[b]);
              for (int c = 0; c < dim; ++c) K(a * nd + c, b * nd + c) += uu;
              if (newton)
                for (int c = 0; c < dim; ++c)
                  for (int d = 0; d < dim; ++d) K(a * nd + c, b * nd + d) += w * conv * N[a] * N[b] * grad_adv(c, d);
              if (tau_lsic > 0)
                for (int c = 0; c < dim; ++c)
                  for (int d = 0; d < dim; ++d) K(a * nd + c, b * nd + d) += w * tau_lsic * div_w(c, a) * div_w(d, b);
              for (int c = 0; c < dim; ++c) {
                K(a * nd + c, b * nd + dim) += w * (-N[b] * div_w(c, a) + tau_supg * adv_grad[a] * epsq * G(b, c));
                K(a * nd + dim, b * nd + c) += w * (N[a] * div_w(c, b) + tau_pspg * G(a, c) * L[b]);
              }
            }
            for (int c = 0; c < dim; ++c)
              F(a * nd + c) +=
                  w * (N[a] * r0_galerkin[c] + tau_supg * adv_grad[a] * r0[c] + tau_lsic * div_w(c, a) * source);
            F(a * nd + dim) += w * (N[a] * source + tau_pspg * G.row(a).dot(r0));
          }
        }
        if (lumped)
          for (int a = 0; a < nn; ++a) {
            const double c = gam[a] * m.measure[e] / nn;
            for (int k = 0; k < dim; ++k) {
              K(a * nd + k, a * nd + k) += c;
              F(a * nd + k) += c * vd(k, a);
            }
          }
        // Scatter: rows of node a, the block of node b starts at offsets[a][b] * nd in each row
        // (only the rows of this rank's nodes).
        const auto& off = m.offsets[e];
        for (int a = 0; a < nn; ++a)
          for (int c = 0; c < nd && m.owned[s[a]]; ++c) {
            const int r = s[a] * nd + c;
            rhs[r] += F(a * nd + c);
            double* row = values + row_offsets[r];
            for (int b = 0; b < nn; ++b) {
              double* block = row + off[a * nn + b] * nd;
              for (int d = 0; d < nd; ++d) block[d] += K(a * nd + c, b * nd + d);
            }
          }
      }
    }
  }

  // Backflow stabilisation of open boundaries: - beta <rho eps (a . n)_- u, w>, integrated with the
  // facet's vertex rule (lumped: diagonal and >= 0, and nothing at nodes where a = 0, so walls meeting
  // the boundary keep their reactions). Exactly zero where the fluid leaves (a . n >= 0).
  if (!stokes)
    for (std::size_t o = 0; o < m.open_facets.size(); ++o) {
      const auto& bc = *m.open_condition[o];
      if (bc.backflow == 0.0) continue;
      const int f = m.open_facets[o];
      double area;
      const Point n = mesh.facet_normal(f, &area);
      for (int i : mesh.facets()[f]) {
        if (!m.owned[i]) continue;
        double an = 0;
        for (int c = 0; c < dim; ++c) an += advection[dim * i + c] * n[c];
        if (an >= 0) continue;
        const double k = -bc.backflow * rho * eps_[i] * an * area / dim;
        for (int c = 0; c < dim; ++c) values[m.diagonal_position(i, c, c)] += k;
      }
    }
  // Open boundaries: <eps p0, w . n> moves to the right-hand side. P1 facet mass matrix:
  // int N_i N_j = |F| (1 + delta_ij) / (dim (dim + 1)).
  for (std::size_t o = 0; o < m.open_facets.size(); ++o) {
    const auto& bc = *m.open_condition[o];
    if (bc.pressure == 0.0) continue;
    const int f = m.open_facets[o];
    double area;
    const Point n = mesh.facet_normal(f, &area);
    const auto& fc = mesh.facets()[f];
    for (int i = 0; i < dim; ++i) {
      if (!m.owned[fc[i]]) continue;
      double eps_int = 0;
      for (int j = 0; j < dim; ++j) eps_int += eps_[fc[j]] * area * (i == j ? 2.0 : 1.0) / (dim * (dim + 1));
      for (int c = 0; c < dim; ++c) rhs[fc[i] * nd + c] -= bc.pressure * eps_int * n[c];
    }
  }
}

template <int dim>
void Solver<dim>::apply_boundary_conditions(double t) {
  Impl& m = *impl_;
  constexpr int nd = Impl::nd;
  auto& a = m.matrix;
  // Keep the momentum rows of boundary nodes for the reactions (force monitors).
  for (std::size_t r = 0; r < m.reaction_nodes.size(); ++r) {
    const int i = m.reaction_nodes[r];
    if (!m.owned[i]) continue;
    const int len = static_cast<int>(m.node_neighbours[i].size()) * nd;
    for (int c = 0; c < dim; ++c) {
      std::memcpy(&m.reaction_values[m.reaction_start[r] + c * len], &a.values[a.row_offsets[i * nd + c]],
                  sizeof(double) * len);
      m.reaction_rhs[r * dim + c] = m.rhs[i * nd + c];
    }
  }
  // Periodic images: add their rows to the source's, then constrain them to the source's values.
  for (std::size_t r = 0; r < m.images.size(); ++r) {
    const int i = m.images[r], src = m.source_of[i];
    if (!m.owned[i]) continue;  // the partition keeps an image with its source
    // A wall / velocity image keeps its velocity rows (set below); its continuity row joins the
    // source's, so that the pressure is periodic there too. (A slip image is a free node: see setup.)
    const int first_row = m.kind[i] == Impl::dirichlet ? dim : 0;
    const int len = static_cast<int>(m.node_neighbours[i].size()) * nd;
    const auto& pos = m.image_positions[r];
    for (int c = first_row; c < nd; ++c) {
      double* row = &a.values[a.row_offsets[i * nd + c]];
      double* target = &a.values[a.row_offsets[src * nd + c]];
      for (std::size_t k = 0; k < pos.size(); ++k)
        for (int d = 0; d < nd; ++d) target[pos[k] * nd + d] += row[k * nd + d];
      m.rhs[src * nd + c] += m.rhs[i * nd + c];
      std::fill_n(row, len, 0.0);
      a.values[m.diagonal_position(i, c, c)] = 1.0;
      row[m.source_index_in_image[r] * nd + c] = -1.0;
      m.rhs[i * nd + c] = 0.0;
    }
  }
  const int n_nodes = mesh_->n_nodes();
  std::vector<double> saved;
  for (int i = 0; i < n_nodes; ++i) {
    if (m.kind[i] == Impl::free_node || !m.owned[i]) continue;
    const int len = static_cast<int>(m.node_neighbours[i].size()) * nd;
    if (m.kind[i] == Impl::dirichlet) {
      const Point g = m.dirichlet_condition[i]->type == BoundaryType::wall
                          ? Point::Zero()
                          : m.dirichlet_condition[i]->velocity(mesh_->nodes()[i], t);
      for (int c = 0; c < dim; ++c) {
        std::fill_n(&a.values[a.row_offsets[i * nd + c]], len, 0.0);
        a.values[m.diagonal_position(i, c, c)] = 1.0;
        m.rhs[i * nd + c] = g[c];
      }
    } else {  // slip: rows k < n_normals become n_k . u = 0, the others the tangential momentum equations
      const auto& Q = m.slip_frame[i];
      const int n_normals = m.slip_n_normals[i];
      saved.assign(static_cast<std::size_t>(dim * len), 0.0);
      double b[dim];
      for (int c = 0; c < dim; ++c) {
        std::memcpy(&saved[c * len], &a.values[a.row_offsets[i * nd + c]], sizeof(double) * len);
        b[c] = m.rhs[i * nd + c];
      }
      for (int k = 0; k < dim; ++k) {
        double* row = &a.values[a.row_offsets[i * nd + k]];
        std::fill_n(row, len, 0.0);
        if (k < n_normals) {
          for (int c = 0; c < dim; ++c) a.values[m.diagonal_position(i, k, c)] = Q(c, k);
          m.rhs[i * nd + k] = 0.0;
        } else {
          double r = 0;
          for (int c = 0; c < dim; ++c) {
            for (int j = 0; j < len; ++j) row[j] += Q(c, k) * saved[c * len + j];
            r += Q(c, k) * b[c];
          }
          m.rhs[i * nd + k] = r;
        }
      }
    }
  }
  // Slip facets: the momentum rows integrate the pressure by parts, -int p div(eps w) = int eps grad p . w -
  // oint eps p w . n, and leave the boundary term out, which is right where w . n = 0 on every facet. A slip node's
  // tangent t is normal to the mean of its facets' normals only: on a curved (polygonal) wall t . n_f != 0 facet by
  // facet, and the rest state u = 0, grad p = rho g would leave -oint eps p N_i t . n_f in the tangential rows (a
  // liquid at rest in a round tank moved, SlipCorners.CurvedTankOfOneSlipNameHoldsLiquidAtRest). So the term goes
  // back on those rows, + int_f eps p N_i (t . n_f) with the exact P1 triple product (compute_solid_pressure), and
  // they read int eps grad p . w. The normal rows are the constraints n . u = 0 and the reactions the rows kept before:
  // a curved wall's node reaction has a tangential part, their sum (force()) is unchanged in meaning, oint eps p n at
  // rest. A periodic image's facets go on its source's rows (the image's
  // rows joined them above). On a straight wall t . n_f is round-off: below straight the facet is skipped, so that
  // straight slip walls and the tangents along a 3D edge run bit for bit.
  constexpr double straight = 1e-12;
  constexpr double k_factorial = dim == 2 ? 1.0 : 2.0, k3_factorial = dim == 2 ? 24.0 : 120.0;
  for (int f : m.slip_facets) {
    const auto& fc = mesh_->facets()[static_cast<std::size_t>(f)];
    double area;
    const Point n = mesh_->facet_normal(f, &area);
    for (int p = 0; p < dim; ++p) {
      int i = fc[p];
      if (m.kind[i] == Impl::dirichlet) continue;
      if (m.source_of[i] >= 0) i = m.source_of[i];
      if (m.kind[i] != Impl::slip || !m.owned[i]) continue;
      const auto& Q = m.slip_frame[i];
      const auto& nb = m.node_neighbours[i];
      for (int k = m.slip_n_normals[i]; k < dim; ++k) {
        const double tn = Q.col(k).dot(n);
        if (std::abs(tn) <= straight) continue;
        double* row = &a.values[a.row_offsets[i * nd + k]];
        for (int q = 0; q < dim; ++q) {
          double eps_pq = 0.0;  // int_f eps N_p N_q / (|f| k! / (k + 3)!)
          for (int r = 0; r < dim; ++r) eps_pq += eps_[fc[r]] * (1.0 + (p == q)) * (1.0 + (q == r) + (p == r));
          const auto j = std::lower_bound(nb.begin(), nb.end(), fc[q]) - nb.begin();
          row[j * nd + dim] += tn * eps_pq * area * k_factorial / k3_factorial;
        }
      }
    }
  }
  if (!m.pressure_fixed && m.owned[m.pressure_pin]) {
    const int i = m.pressure_pin;
    std::fill_n(&a.values[a.row_offsets[i * nd + dim]], m.node_neighbours[i].size() * nd, 0.0);
    a.values[m.diagonal_position(i, dim, dim)] = 1.0;
    m.rhs[i * nd + dim] = 0.0;
  }
}

// ---- time stepping ----------------------------------------------------------------------------

template <int dim>
StepReport Solver<dim>::iterate(double dt, double t_new, int max_iterations) {
  if (!impl_->ready) setup();
  Impl& m = *impl_;
  constexpr int nd = Impl::nd;
  const int n_nodes = mesh_->n_nodes();
  StepReport report;
  std::vector<double> advection = u_;
  // Time-derivative coefficients: backward Euler, or BDF2 once a previous step exists.
  const bool bdf2 = parameters_.time_scheme == TimeScheme::bdf2 && !parameters_.steady && !u_previous_.empty();
  if (bdf2) {
    const double omega = dt / dt_previous_;
    bdf_[0] = (1 + 2 * omega) / (1 + omega);
    bdf_[1] = 1 + omega;
    bdf_[2] = -omega * omega / (1 + omega);
    for (std::size_t j = 0; j < advection.size(); ++j) advection[j] = (1 + omega) * u_[j] - omega * u_previous_[j];
  } else {
    bdf_[0] = 1.0, bdf_[1] = 1.0, bdf_[2] = 0.0;
  }
  std::vector<double> x_prev(m.solution.size());
  for (int i = 0; i < n_nodes; ++i) {
    for (int c = 0; c < dim; ++c) x_prev[i * nd + c] = u_[dim * i + c];
    x_prev[i * nd + dim] = p_[i];
  }
  double first_change = 0;
  std::vector<double> x;
  const long factorisations = linear_solver_->n_factorisations();
  const long backoff_solves = linear_solver_->n_backoff_solves();
  for (int k = 0; k < max_iterations; ++k) {
    auto t0 = Clock::now();
    assemble_system(advection, dt, t_new);
    apply_boundary_conditions(t_new);
    report.assembly_seconds += seconds_since(t0);
    t0 = Clock::now();
    linear_solver_->factorise(m.matrix);
    linear_solver_->solve(m.rhs, x);
    report.solve_seconds += seconds_since(t0);
    ++report.n_iterations;
    report.n_linear_iterations += linear_solver_->n_iterations();
    report.n_factorisations = static_cast<int>(linear_solver_->n_factorisations() - factorisations);
    report.n_backoff_solves = static_cast<int>(linear_solver_->n_backoff_solves() - backoff_solves);
    report.backoff_solves_left = linear_solver_->backoff_solves_left();
    if (!m.pressure_fixed) {  // zero mean pressure
      double pv = 0, v = 0;
      for (int i = 0; i < n_nodes; ++i) pv += m.lumped_volume[i] * x[i * nd + dim], v += m.lumped_volume[i];
      for (int i = 0; i < n_nodes; ++i) x[i * nd + dim] -= pv / v;
    }
    double diff = 0, norm = 0;
    bool finite = true;
    for (std::size_t j = 0; j < x.size(); ++j) {
      finite = finite && std::isfinite(x[j]);
      diff += (x[j] - x_prev[j]) * (x[j] - x_prev[j]);
      norm += x[j] * x[j];
    }
    if (!finite)
      throw DivergenceError(
          "the fluid solution is not finite (NaN or Inf) at t = " + std::to_string(t_new),
          "fluid step " + std::to_string(step_ + 1),
          "reduce the time step, refine the mesh or check the boundary conditions; the last good state is kept");
    report.change = std::sqrt(diff / std::max(norm, 1e-300));
    if (k == 0) first_change = report.change;
    if (k >= 2 && report.change > parameters_.divergence_growth * first_change)
      throw DivergenceError("the non-linear iterations diverge (change grew from " + std::to_string(first_change) +
                                " to " + std::to_string(report.change) + ")",
                            "fluid step " + std::to_string(step_ + 1),
                            "reduce the time step or use Picard iterations; the last good state is kept");
    x_prev = x;
    for (int i = 0; i < n_nodes; ++i)
      for (int c = 0; c < dim; ++c) advection[dim * i + c] = x[i * nd + c];
    if (max_iterations > 1 && report.change < parameters_.tolerance) break;
  }
  if (max_iterations > 1 && report.change >= parameters_.tolerance)
    log::warning("fluid: " + std::to_string(max_iterations) +
                 " non-linear iterations did not reach the tolerance (change " + std::to_string(report.change) + ")");
  // Commit.
  m.solution = x;
  compute_reactions();
  if (parameters_.time_scheme == TimeScheme::bdf2 && !parameters_.steady) {
    u_previous_ = u_;
    dt_previous_ = dt;
  }
  const bool porosity_change =
      parameters_.solid_flux_from_porosity_change && !parameters_.steady && !eps_previous_.empty();
  for (int i = 0; i < n_nodes; ++i) {
    for (int c = 0; c < dim; ++c) u_[dim * i + c] = x[i * nd + c];
    p_[i] = x[i * nd + dim];
  }
  // Divergence norm at element centroids.
  const auto& mesh = *mesh_;
  double div2 = 0;
  for (int e = 0; e < mesh.n_simplices(); ++e) {
    const auto& s = mesh.simplices()[e];
    const auto& G = m.grad[e];
    double r = 0, eps_c = 0;
    Point grad_eps = Point::Zero(), uc = Point::Zero(), xc = Point::Zero();
    for (int a = 0; a <= dim; ++a) {
      eps_c += eps_[s[a]] / (dim + 1);
      grad_eps += eps_[s[a]] * G.row(a).transpose();
      uc += velocity_at_node(s[a]) / (dim + 1);
      xc += mesh.nodes()[s[a]] / (dim + 1);
      if (porosity_change)
        r += (eps_[s[a]] - eps_previous_[s[a]]) / dt / (dim + 1);
      else
        for (int c = 0; c < dim; ++c) r += G(a, c) * solid_flux_[dim * s[a] + c];
    }
    double div_u = 0;
    for (int a = 0; a <= dim; ++a)
      for (int c = 0; c < dim; ++c) div_u += G(a, c) * u_[dim * s[a] + c];
    r += eps_c * div_u + uc.dot(grad_eps);
    if (mass_source_) r -= mass_source_(xc, t_new);
    div2 += m.measure[e] * r * r;
  }
  report.divergence_norm = std::sqrt(div2);
  if (!parameters_.steady) eps_previous_ = eps_;
  report_ = report;
  return report;
}

template <int dim>
StepReport Solver<dim>::step(double dt) {
  if (!(dt > 0) && !parameters_.steady) throw Error("time step must be positive", "fluid step");
  const StepReport r = iterate(dt, time_ + dt, parameters_.max_iterations);
  time_ += dt;
  ++step_;
  return r;
}

template <int dim>
StepReport Solver<dim>::solve_steady() {
  if (!parameters_.steady) throw Error("solve_steady needs Parameters::steady", "fluid");
  return iterate(1.0, time_, parameters_.stokes ? 1 : std::max(parameters_.max_iterations, 2));
}

template <int dim>
double Solver<dim>::assemble(double dt) {
  if (!impl_->ready) setup();
  const auto t0 = Clock::now();
  assemble_system(u_, dt, time_ + dt);
  apply_boundary_conditions(time_ + dt);
  return seconds_since(t0);
}

template <int dim>
const CsrMatrix& Solver<dim>::system_matrix() const {
  return impl_->matrix;
}

template <int dim>
const std::vector<double>& Solver<dim>::system_rhs() const {
  return impl_->rhs;
}

// ---- monitors ---------------------------------------------------------------------------------

template <int dim>
double Solver<dim>::flux(const std::string& name) const {
  const auto& mesh = *mesh_;
  double total = 0;
  for (int f : mesh.facets_of(name)) {
    double area;
    const Point n = mesh.facet_normal(f, &area);
    const auto& fc = mesh.facets()[f];
    for (int i = 0; i < dim; ++i)
      for (int j = 0; j < dim; ++j)
        total += eps_[fc[i]] * velocity_at_node(fc[j]).dot(n) * area * (i == j ? 2.0 : 1.0) / (dim * (dim + 1));
  }
  return total;
}

// A node on two boundaries counts in the force of each, and its reaction holds both their parts: a wall's corner with
// a velocity inlet holds p h / 2 of the inlet's push, an O(h) part of the wall's force (BoundaryForce.*; next to an
// open boundary, whose traction is imposed, the corner's reaction is the wall's alone). Splitting it would need the
// traction on each facet, which the reactions do not give (docs/fluid.md "Running, output, restart").
template <int dim>
typename Solver<dim>::Point Solver<dim>::force(const std::string& name) const {
  const Impl& m = *impl_;
  Point total = Point::Zero();
  if (!m.ready || report_.n_iterations == 0) return total;
  Point solid = Point::Zero();
  for (int i : mesh_->nodes_of(name)) {
    auto it = std::lower_bound(m.reaction_nodes.begin(), m.reaction_nodes.end(), i);
    if (it == m.reaction_nodes.end() || *it != i) continue;  // open boundary: no reaction
    const std::size_t r = static_cast<std::size_t>(it - m.reaction_nodes.begin());
    for (int c = 0; c < dim; ++c) {
      total[c] -= m.reaction_force[r * dim + c];
      solid[c] += m.solid_pressure[r * dim + c];
    }
  }
  if (m.solid_pressure_any) total += solid;  // fluid only: the reactions' sum untouched, bit for bit
  return total;
}

template <int dim>
typename Dim<dim>::Spin Solver<dim>::torque(const std::string& name, const Point& centre) const {
  const Impl& m = *impl_;
  typename Dim<dim>::Spin total = Dim<dim>::Spin::Zero();
  if (!m.ready || report_.n_iterations == 0) return total;
  for (int i : mesh_->nodes_of(name)) {
    auto it = std::lower_bound(m.reaction_nodes.begin(), m.reaction_nodes.end(), i);
    if (it == m.reaction_nodes.end() || *it != i) continue;  // open boundary: no reaction
    const std::size_t r = static_cast<std::size_t>(it - m.reaction_nodes.begin());
    Point f;  // the node's share of force(name)
    for (int c = 0; c < dim; ++c)
      f[c] = -m.reaction_force[r * dim + c] + (m.solid_pressure_any ? m.solid_pressure[r * dim + c] : 0.0);
    total += Dim<dim>::cross_to_spin(Point(mesh_->nodes()[static_cast<std::size_t>(i)] - centre), f);
  }
  return total;
}

template <int dim>
int Solver<dim>::velocity_constraint(int node, Eigen::Matrix<double, dim, dim>& frame) const {
  const Impl& m = *impl_;
  if (!m.ready) throw Error("the fluid is not set up yet", "fluid::Solver::velocity_constraint", "step it first");
  if (node < 0 || node >= mesh_->n_nodes())
    throw Error("node " + std::to_string(node) + " is not a node of the mesh", "fluid::Solver::velocity_constraint");
  const auto i = static_cast<std::size_t>(node);
  frame = Eigen::Matrix<double, dim, dim>::Identity();
  if (m.kind[i] == Impl::dirichlet) return dim;
  if (m.kind[i] != Impl::slip) return 0;
  frame = m.slip_frame[i];
  return m.slip_n_normals[i];
}

template <int dim>
void Solver<dim>::add_boundary_impulse(int node, const Point& impulse, double dt) {
  Impl& m = *impl_;
  auto it = std::lower_bound(m.reaction_nodes.begin(), m.reaction_nodes.end(), node);
  if (!m.ready || it == m.reaction_nodes.end() || *it != node)
    throw Error("node " + std::to_string(node) + " is on no wall, velocity or slip boundary",
                "fluid::Solver::add_boundary_impulse");
  const std::size_t r = static_cast<std::size_t>(it - m.reaction_nodes.begin());
  // reaction_force is the boundary's force on the fluid (force() negates it); the fluid passes +impulse / dt on.
  for (int c = 0; c < dim; ++c) m.reaction_force[r * dim + c] -= impulse[c] / dt;
}

template <int dim>
void Solver<dim>::compute_reactions() {
  Impl& m = *impl_;
  constexpr int nd = Impl::nd;
  std::fill(m.reaction_force.begin(), m.reaction_force.end(), 0.0);
  for (std::size_t r = 0; r < m.reaction_nodes.size(); ++r) {
    const int i = m.reaction_nodes[r];
    if (!m.owned[i]) continue;
    const int len = static_cast<int>(m.node_neighbours[i].size()) * nd;
    for (int c = 0; c < dim; ++c) {
      const double* row = &m.reaction_values[m.reaction_start[r] + c * len];
      const int* cols = &m.matrix.columns[m.matrix.row_offsets[i * nd + c]];
      double residual = -m.reaction_rhs[r * dim + c];
      for (int j = 0; j < len; ++j) residual += row[j] * m.solution[cols[j]];
      m.reaction_force[r * dim + c] = residual;  // the force of the boundary on the fluid, negated
    }
  }
  linear_solver_->sum_over_ranks(m.reaction_force);
  compute_solid_pressure();
}

// The walls' share of the pore pressure that the fluid's reactions leave out (docs/coupling.md "How momentum is
// exchanged"): model A gives the fluid -eps grad p and the grains -phi grad p; the fluid's rows -int p div(eps w) put
// oint eps p n on the walls' reactions, the grains' pressure force -int phi grad p = -oint p phi n + int p grad phi
// holds the walls' push on the solid share, whose reaction is this: per boundary node i, int p_h phi_h N_i n over the
// facets of the wall, velocity and slip boundaries (exact for the P1 product on a (dim - 1)-simplex with k = dim - 1:
// int_f N_a N_b N_c = |f| k! (1 + d_ab)(1 + d_bc + d_ac) / (k + 3)!, d the Kronecker delta), so that the node shares
// sum to oint p_h phi_h n and a node on two boundaries carries both boundaries' parts, as its reaction does. The
// pressure and porosity of the solve (every rank holds the whole solution: no sum over the ranks).
template <int dim>
void Solver<dim>::compute_solid_pressure() {
  Impl& m = *impl_;
  constexpr int nd = Impl::nd;
  if (m.solid_pressure_any) std::fill(m.solid_pressure.begin(), m.solid_pressure.end(), 0.0);
  m.solid_pressure_any = false;
  constexpr double k_factorial = dim == 2 ? 1.0 : 2.0, k3_factorial = dim == 2 ? 24.0 : 120.0;
  const auto& mesh = *mesh_;
  for (int f : m.solid_pressure_facets) {
    const auto& fc = mesh.facets()[static_cast<std::size_t>(f)];
    double phi[dim], p[dim];
    bool solid = false;
    for (int a = 0; a < dim; ++a) {
      phi[a] = 1.0 - eps_[static_cast<std::size_t>(fc[a])];
      p[a] = m.solution[static_cast<std::size_t>(fc[a] * nd + dim)];
      solid = solid || phi[a] != 0.0;
    }
    if (!solid) continue;  // fluid only (phi = 0): nothing, not even a signed zero
    m.solid_pressure_any = true;
    double area;
    const Point n = mesh.facet_normal(f, &area);
    for (int a = 0; a < dim; ++a) {
      double share = 0.0;  // int_f p_h phi_h N_a / (|f| k! / (k + 3)!)
      for (int b = 0; b < dim; ++b)
        for (int c = 0; c < dim; ++c) share += p[b] * phi[c] * (1.0 + (a == b)) * (1.0 + (b == c) + (a == c));
      const auto it = std::lower_bound(m.reaction_nodes.begin(), m.reaction_nodes.end(), fc[a]);
      const std::size_t r = static_cast<std::size_t>(it - m.reaction_nodes.begin());
      for (int c = 0; c < dim; ++c) m.solid_pressure[r * dim + c] += share * area * k_factorial / k3_factorial * n[c];
    }
  }
}

// ---- restart ----------------------------------------------------------------------------------

template <int dim>
void Solver<dim>::save(std::ostream& out) const {
  auto put = [&](const void* p, std::size_t n) {
    out.write(static_cast<const char*>(p), static_cast<std::streamsize>(n));
  };
  const std::uint64_t header[3] = {restart_magic, static_cast<std::uint64_t>(dim),
                                   static_cast<std::uint64_t>(mesh_->n_nodes())};
  linear_solver_->refresh_factorisation();  // see save's comment: the next solve refactorises
  put(header, sizeof header);
  put(&time_, sizeof time_);
  put(&step_, sizeof step_);
  put(u_.data(), sizeof(double) * u_.size());
  put(p_.data(), sizeof(double) * p_.size());
  const std::uint64_t n_previous = eps_previous_.size();
  put(&n_previous, sizeof n_previous);
  put(eps_previous_.data(), sizeof(double) * eps_previous_.size());
  if (parameters_.time_scheme == TimeScheme::bdf2) {  // backward-Euler states keep their old layout
    const std::uint64_t n_u_previous = u_previous_.size();
    put(&n_u_previous, sizeof n_u_previous);
    put(u_previous_.data(), sizeof(double) * u_previous_.size());
    put(&dt_previous_, sizeof dt_previous_);
  }
  if (!out) throw Error("writing the fluid state failed", "fluid restart");
}

template <int dim>
void Solver<dim>::load(std::istream& in) {
  auto get = [&](void* p, std::size_t n) { in.read(static_cast<char*>(p), static_cast<std::streamsize>(n)); };
  std::uint64_t header[3];
  get(header, sizeof header);
  if (!in || header[0] != restart_magic) throw Error("not a fluid state (bad header)", "fluid restart");
  if (header[1] != static_cast<std::uint64_t>(dim) || header[2] != static_cast<std::uint64_t>(mesh_->n_nodes()))
    throw Error("the fluid state is for dim " + std::to_string(header[1]) + " with " + std::to_string(header[2]) +
                    " nodes, this mesh has " + std::to_string(mesh_->n_nodes()),
                "fluid restart", "restart with the same mesh");
  double t;
  long s;
  std::vector<double> u(u_.size()), p(p_.size());
  get(&t, sizeof t);
  get(&s, sizeof s);
  get(u.data(), sizeof(double) * u.size());
  get(p.data(), sizeof(double) * p.size());
  std::uint64_t n_previous = 0;
  get(&n_previous, sizeof n_previous);
  if (!in || (n_previous != 0 && n_previous != p_.size())) throw Error("the fluid state is truncated", "fluid restart");
  std::vector<double> eps_previous(n_previous);
  get(eps_previous.data(), sizeof(double) * eps_previous.size());
  std::vector<double> u_previous;
  double dt_previous = 0;
  if (parameters_.time_scheme == TimeScheme::bdf2) {
    std::uint64_t n_u_previous = 0;
    get(&n_u_previous, sizeof n_u_previous);
    if (!in || (n_u_previous != 0 && n_u_previous != u_.size()))
      throw Error("the fluid state has no BDF2 history", "fluid restart",
                  "restart with the time scheme of the run that wrote it");
    u_previous.resize(n_u_previous);
    get(u_previous.data(), sizeof(double) * u_previous.size());
    get(&dt_previous, sizeof dt_previous);
  }
  if (!in) throw Error("the fluid state is truncated", "fluid restart");
  u_previous_ = std::move(u_previous);
  dt_previous_ = dt_previous;
  eps_previous_ = std::move(eps_previous);
  time_ = t;
  step_ = s;
  u_ = std::move(u);
  p_ = std::move(p);
  report_ = {};  // the force monitors need a step on the loaded state
  linear_solver_->refresh_factorisation();
}

template class Solver<2>;
template class Solver<3>;

}  // namespace grainflow::fluid
