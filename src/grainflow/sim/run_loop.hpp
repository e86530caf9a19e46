#pragma once
// The one run loop of grainflow: output directory and log, the resolved case.toml, monitors.csv and
// the .pvd series (opened fresh or reopened on restart), the step loop with fields every
// output.interval and checkpoints every output.checkpoint_interval (step cadences), the progress
// line, error wrapping (where the output is, how to restart), the checkpoint header and its atomic
// write, the final picture and the RunSummary. What is simulated is a RunModel: the grain run
// (simulation.cpp), the fluid run (fluid_run.cpp), and the coupled run to come.
//
// checkpoint.bin: 8 magic bytes (the model's), int64 {dim, step, output index}, the model's state.
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "grainflow/io/vtk.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/simulation.hpp"

namespace grainflow {
namespace grains {
template <int dim>
class GrainSystem;
}
namespace fluid {
template <int dim>
class Solver;
}
}  // namespace grainflow

namespace grainflow::sim {

// The state objects of a model, for a caller that reads and edits them between steps (the Python
// module's NumPy views); null where the model has none. A coupled model sets both.
struct ModelState {
  grains::GrainSystem<2>* grains_2d = nullptr;
  grains::GrainSystem<3>* grains_3d = nullptr;
  fluid::Solver<2>* fluid_2d = nullptr;
  fluid::Solver<3>* fluid_3d = nullptr;
  // A coupled model's fluid force [N] and torque [N m] on each fixed set (coupling::CoupledStepper::
  // fixed_fluid_force, fixed_fluid_torque; rows in the order of Case::fixed_tags), copies flattened row
  // by row (dim and 1 (2D) or 3 values per set); empty before the first step and for other models.
  std::vector<double> fixed_fluid_force, fixed_fluid_torque;
};

// What differs between runs. The loop owns step and output counters, files and cadences; the model
// owns its state. Calls are per step (virtual dispatch is not a cost here).
class RunModel {
 public:
  virtual ~RunModel() = default;

  virtual int dimension() const = 0;
  // "2D", "3D fluid", ...: shown in the first log line.
  virtual std::string label() const = 0;
  // Simulated time of the current state.
  virtual double time() const = 0;
  // A steady model is solved once (solve_steady) instead of stepped; it writes no initial state.
  virtual bool steady() const { return false; }

  // Fresh run: build the state from the case; returns the case to write as case.toml (resolved).
  virtual Case build() = 0;
  // Restart: get ready to load a checkpoint payload (load follows).
  virtual void prepare_restart() {}

  // Checkpoint: 8 magic bytes, the name in "not a NAME checkpoint", and the payload.
  virtual const char* checkpoint_magic() const = 0;
  virtual std::string checkpoint_name() const = 0;
  virtual void save(std::ostream& out) const = 0;
  // dir: the output directory (dir/checkpoint.bin is read); output_index: of the next field
  // output (the last one written is output_index - 1).
  virtual void load(std::istream& in, const std::string& dir, long output_index) = 0;
  // Restart: refusals of the loaded state under the case restarted with (its --set), after load and before
  // anything in dir is written; step: the checkpoint's step count (the restart's first step is step + 1);
  // checkpoint_case: the case the checkpoint was written with (dir/case.toml, before this restart's --set).
  virtual void check_restart(const std::string& /*dir*/, long /*step*/, const Case& /*checkpoint_case*/) {}
  // After step() threw: the restart from the last checkpoint (in dir; checkpoint_case: its case, dir/case.toml)
  // that continues, where the plain `grainflow restart DIR` would be refused again ("`grainflow restart DIR --set
  // KEY=VALUE` continues from the last checkpoint (why)", what the refusal's hint names); "" where the plain one
  // continues (the default).
  virtual std::string continuing_restart(const std::string& /*dir*/, const Case& /*checkpoint_case*/) const {
    return {};
  }

  // Monitors: the column names, and a row for the current state (wall: seconds of the last step).
  virtual std::vector<std::string> monitor_columns() const = 0;
  virtual void monitor_row(std::vector<double>& row, long step, double wall) const = 0;

  // Field output: the .pvd stems (dir/STEM.pvd), and the files of output number `index`, each added
  // to its series (series[k] is series_stems()[k]).
  virtual std::vector<std::string> series_stems() const = 0;
  virtual void write_fields(const std::string& dir, long index, std::vector<io::PvdCollection>& series) = 0;

  // One step of dt from step number `step` (counted before it); returns the progress line's note.
  virtual std::string step(double dt, long step) = 0;
  virtual void solve_steady() {}

  // The final picture at png (or why there is none); returns RunSummary::picture.
  virtual std::string write_picture(const std::string& png) = 0;
  // Model counts of the summary (bodies, particles).
  virtual void summarise(RunSummary&) const {}

  // The state behind the model, once built (or loaded).
  virtual ModelState state() { return {}; }

  // Whether the model runs on several MPI ranks (mpirun): every rank steps it with the same state
  // and decisions and rank 0 alone writes output. The fluid run (its PETSc solve distributed) does.
  virtual bool runs_on_mpi_ranks() const { return false; }
};

// The models of the runs, made from a case that must outlive them: the grain run (simulation.cpp)
// and the fluid run (fluid_run.cpp).
std::unique_ptr<RunModel> make_grain_model(const Case& c);
std::unique_ptr<RunModel> make_fluid_model(const Case& c);

// Runs the model of case c, fresh or (restart) from settings.output_dir/checkpoint.bin. c is the
// case the model was made from (on restart the resolved case read from the output directory).
RunSummary run_loop(RunModel& model, const Case& c, const RunSettings& settings, bool restart);

// run_loop in parts, for a caller that drives the steps itself (sim/session.hpp, the Python
// module): opened (fresh or from the checkpoint) by the constructor, stepped, closed. The same
// files, cadences, progress line and error messages as run_loop, which is open + run_to(n_steps())
// + close. model, c and settings must outlive it.
class RunLoop {
 public:
  RunLoop(RunModel& model, const Case& c, const RunSettings& settings, bool restart);
  ~RunLoop();
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;

  // Steps done since the start of the run (restarts included), and the step count of time.end
  // (a steady model: one step, the steady solve).
  long step_index() const;
  long n_steps() const;
  bool finished() const;
  // One step with its monitor row, and fields and checkpoint at their cadences; returns the
  // progress note. Throws past the last step.
  std::string step();
  // Steps up to step number min(last, n_steps()) with the progress line; returns the steps done.
  long run_to(long last);
  // Fields and checkpoint now, besides those of the cadences.
  void write_fields();
  void write_checkpoint();
  // The summary (steps done by this object, wall time since it was opened) and the final picture; closes
  // log.txt (as the destructor does), unless a later run has opened its own: what the run logs after this
  // (steps taken after a close) reaches stderr only.
  RunSummary close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace grainflow::sim
