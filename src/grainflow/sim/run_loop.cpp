#include "grainflow/sim/run_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>

#include "grainflow/core/atomic_file.hpp"
#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/core/progress.hpp"
#include "grainflow/fluid/linear_solver.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/sim/grain_model.hpp"

namespace grainflow::sim {
namespace {

constexpr std::size_t magic_size = 8;

// Steps between two events of period `interval` (at least one).
long steps_per(double interval, double dt) { return std::max(1L, std::lround(interval / dt)); }

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void write_text(const std::string& path, const std::string& text) {
  write_atomically(path, [&](std::ostream& o) { o << text; });
}

class Loop {
 public:
  Loop(RunModel& model, const Case& c, const RunSettings& settings)
      : model_(model), case_(c), settings_(settings), dir_(settings.output_dir) {}

  // Fresh run: build from the case, write the resolved case and the initial state.
  void start() {
    check_ranks();
    prepare_directory();
    log::info("grainflow: " + case_.title + " (" + model_.label() + "), output in " + dir_);
    Case resolved = model_.build();
    if (writer_) write_text(dir_ + "/case.toml", config::to_toml(resolved));
    open_series(0.0, false);
    if (!model_.steady()) {
      write_fields();
      write_monitor_row(0.0);
    }
  }

  // Restart: the resolved case was parsed by the caller; load the checkpoint. Everything that can
  // fail (the checkpoint, the motions, the model's refusals of the loaded state, reading the monitors and
  // the series) comes before the first write (log.txt, case.toml, monitors.csv, the .pvd), so a failed
  // restart leaves the directory as it was.
  void resume() {
    restarted_ = true;
    check_ranks();
    model_.prepare_restart();
    read_checkpoint();
    apply_restart_motions();
    config::parse_file(dir_ + "/case.toml", checkpoint_case_);  // the case the checkpoint was written with
    model_.check_restart(dir_, step_, checkpoint_case_);
    std::optional<io::MonitorWriter::Reopening> monitors;
    if (writer_) {
      monitors.emplace(
          io::MonitorWriter::prepare_reopen(dir_ + "/monitors.csv", model_.monitor_columns(), model_.time()));
      for (const std::string& stem : model_.series_stems()) {
        const std::string p = dir_ + "/" + stem + ".pvd";
        if (std::filesystem::exists(p)) io::read_pvd(p);  // throws on a damaged .pvd before anything is written
      }
    }
    prepare_directory();
    note_restart_case();
    log::info("grainflow: restarting " + case_.title + " at t = " + std::to_string(model_.time()) + " s (step " +
              std::to_string(step_) + ")");
    if (writer_) monitors_.emplace(io::MonitorWriter::reopen(std::move(*monitors)));
    open_series(model_.time(), true);
  }

  RunSummary run() {
    const auto start = std::chrono::steady_clock::now();
    long steps_done = 0;
    keeping_output([&] {
      if (model_.steady()) {
        run_steady();
        steps_done = 1;
      } else {
        steps_done = run_transient(n_total());
      }
    });
    return summary(start, steps_done);
  }

  // The parts of run() for RunLoop.
  long step_index() const { return step_; }
  long n_total() const { return model_.steady() ? 1 : std::lround(case_.time.end / case_.time.dt); }
  std::string step() {
    std::string note;
    keeping_output([&] {
      if (model_.steady())
        run_steady();
      else
        note = step_once();
    });
    return note;
  }
  long run_to(long last) {
    long steps_done = 0;
    keeping_output([&] {
      if (model_.steady()) {
        if (step_ == 0 && last > 0) {
          run_steady();
          steps_done = 1;
        }
      } else {
        steps_done = run_transient(std::min(last, n_total()));
      }
    });
    return steps_done;
  }
  void write_extra_fields() {
    keeping_output([&] { write_fields(); });
  }
  void write_extra_checkpoint() {
    keeping_output([&] { write_checkpoint(); });
  }
  // RunLoop's end: log.txt closed unless a later run has opened its own (run_loop's caller, the CLI, logs its
  // report there after the loop and leaves the file to the process's end).
  void close_log() {
    if (log_opening_ != 0) log::close_file(log_opening_);
    log_opening_ = 0;
  }

  RunSummary summary(std::chrono::steady_clock::time_point start, long steps_done) {
    RunSummary s;
    s.wall_seconds = seconds_since(start);
    s.output_dir = dir_;
    s.n_steps = steps_done;
    s.t_end = model_.time();
    model_.summarise(s);
    s.picture = writer_ ? model_.write_picture(dir_ + "/final.png") : dir_ + "/final.png (written by MPI rank 0)";
    return s;
  }

 private:
  // On several MPI ranks (mpirun, PETSc builds) every rank runs the model with the same state and
  // decisions; rank 0 alone (writer_) writes files and the progress line, the others only log errors.
  void check_ranks() {
    fluid::start_mpi_if_launched();  // done by main already; a Python script under mpirun starts it here
    writer_ = fluid::mpi_rank() == 0;
    const int n_ranks = fluid::mpi_size();
    if (n_ranks == 1) return;
    if (!writer_) log::set_level(log::Level::error);
    if (!model_.runs_on_mpi_ranks())
      throw Error("this " + model_.label() + " run cannot run on " + std::to_string(n_ranks) + " MPI ranks",
                  case_.source,
                  "only fluid-only runs with fluid.linear_solver = \"petsc\" are distributed; run grain and "
                  "coupled cases as one process (without mpirun)");
  }

  void prepare_directory() {
    if (!writer_) return;
    make_directories(dir_);
    log_opening_ = log::open_file(dir_ + "/log.txt");
  }

  // diverged: a DivergenceError, whose plain restart (deterministic) diverges again in the same step, and whose usual
  // remedy, a smaller time.dt, the checkpoint holds (check_restart_keys): a new run from the case takes it.
  std::string kept_output_hint(const Error& e, bool diverged) const {
    std::string restart;
    const std::string continuing = has_checkpoint_ ? model_.continuing_restart(dir_, checkpoint_case()) : "";
    if (!continuing.empty()) {
      restart = "; " + continuing;
    } else if (diverged && !model_.steady()) {
      char dt[32];
      std::snprintf(dt, sizeof dt, "%.3g", case_.time.dt / 2);
      restart =
          std::string("; ") +
          (has_checkpoint_ ? "the checkpoint holds time.dt (`grainflow restart " + dir_ + "` diverges again): " : "") +
          "a smaller time.dt needs a new run, `grainflow run " + (restarted_ ? std::string("CASE") : case_.source) +
          " --set time.dt=" + dt + "`";
    } else if (has_checkpoint_) {
      restart = "; `grainflow restart " + dir_ + "` continues from the last checkpoint";
      if (case_pending_)
        restart += " with the case it was written with (" + dir_ +
                   "/case.toml: this restart's --set is saved with its first checkpoint, and it wrote none)";
    }
    return (e.hint().empty() ? "" : e.hint() + "; ") + std::string("the output written so far is in ") + dir_ +
           restart;
  }

  // Restart: case.toml must stay the case of checkpoint.bin, the one a later restart continues with.
  // The case restarted with (case.toml with the restart's --set) is written at once when it is the
  // same case, else just before the restarted run's first checkpoint: a restart refused or diverged
  // before one leaves case.toml as it was, and `grainflow restart DIR` continues as before it.
  void note_restart_case() {
    Case resolved = case_;  // to_toml visits (non-const)
    pending_case_text_ = config::to_toml(resolved);
    case_pending_ = config::to_toml(checkpoint_case_) != pending_case_text_;  // (resume parsed dir/case.toml)
    if (!case_pending_) write_restart_case();
  }
  // The case of the last checkpoint (dir/case.toml): the one restarted with, but the one before its --set while
  // that is pending
  const Case& checkpoint_case() const { return case_pending_ ? checkpoint_case_ : case_; }

  void write_restart_case() {
    if (writer_) write_text(dir_ + "/case.toml", pending_case_text_);
    pending_case_text_.clear();
    case_pending_ = false;
  }

  void run_steady() {
    const auto t0 = std::chrono::steady_clock::now();
    model_.solve_steady();
    step_ = 1;
    write_monitor_row(seconds_since(t0));
    output_index_ = 0;
    write_fields();
    write_checkpoint();
  }

  // Steps up to step number `last` with the progress line; returns the steps done.
  long run_transient(long last) {
    Progress progress(model_.time(), last == n_total() ? case_.time.end : case_.time.dt * double(last),
                      writer_ && !settings_.quiet && case_.output.progress && Progress::stderr_is_terminal());
    long steps_done = 0;
    try {
      while (step_ < last) {
        const std::string note = step_once();
        ++steps_done;
        progress.update(model_.time(), step_, note);
      }
    } catch (...) {
      progress.finish();
      throw;
    }
    progress.finish();
    return steps_done;
  }

  // One step with its monitor row, and the fields and checkpoint their cadences (and the last step) call for.
  std::string step_once() {
    const double dt = case_.time.dt;
    const long n = n_total();
    const long output_every = steps_per(case_.output.interval, dt);
    const long checkpoint_every =
        case_.output.checkpoint_interval > 0 ? steps_per(case_.output.checkpoint_interval, dt) : 0;
    const auto t0 = std::chrono::steady_clock::now();
    const std::string note = model_.step(dt, step_);
    ++step_;
    write_monitor_row(seconds_since(t0));
    if (step_ % output_every == 0 || step_ == n) write_fields();
    if ((checkpoint_every > 0 && step_ % checkpoint_every == 0) || step_ == n) write_checkpoint();
    fluid::note_step_done();
    return note;
  }

  // Errors name the output kept and how to restart.
  template <class F>
  void keeping_output(F&& f) {
    try {
      f();
    } catch (const DivergenceError& e) {
      throw DivergenceError(e.message(), e.where(), kept_output_hint(e, true));
    } catch (const Error& e) {
      throw Error(e.message(), e.where(), kept_output_hint(e, false));
    }
  }

  void open_series(double t, bool reopen) {
    if (!writer_) return;
    if (!reopen) monitors_.emplace(dir_ + "/monitors.csv", model_.monitor_columns());  // resume() reopens it
    for (const std::string& stem : model_.series_stems()) {
      const std::string p = dir_ + "/" + stem + ".pvd";
      series_.push_back(reopen ? io::PvdCollection::reopen(p, t) : io::PvdCollection(p));
    }
  }

  void write_monitor_row(double wall) {
    row_.clear();
    model_.monitor_row(row_, step_, wall);
    if (writer_) monitors_->write_row(row_);
  }

  void write_fields() {
    if (writer_) model_.write_fields(dir_, output_index_, series_);
    ++output_index_;
  }

  void write_checkpoint() {
    // case.toml first: a run killed between the two leaves the restart's case with the checkpoint
    // before it, which a restart continues (the other order would pair a new checkpoint with the old case)
    if (case_pending_) write_restart_case();
    if (writer_)
      write_atomically(
          dir_ + "/checkpoint.bin",
          [&](std::ostream& out) {
            out.write(model_.checkpoint_magic(), magic_size);
            const std::int64_t header[3] = {model_.dimension(), step_, output_index_};
            out.write(reinterpret_cast<const char*>(header), sizeof header);
            model_.save(out);
          },
          true);
    has_checkpoint_ = true;
  }

  void read_checkpoint() {
    const std::string path = dir_ + "/checkpoint.bin";
    std::ifstream in(path, std::ios::binary);
    if (!in)
      throw Error("no checkpoint to restart from", path, "the run wrote none yet; start it again with `grainflow run`");
    char magic[magic_size];
    std::int64_t header[3];
    in.read(magic, sizeof magic);
    in.read(reinterpret_cast<char*>(header), sizeof header);
    const char* expected = model_.checkpoint_magic();
    if (!in || !std::equal(magic, magic + sizeof magic, expected))
      throw Error("not a " + model_.checkpoint_name() + " checkpoint (or a truncated one)", path);
    if (header[0] != model_.dimension())
      throw Error("checkpoint is " + std::to_string(header[0]) + "D but the case is " +
                      std::to_string(model_.dimension()) + "D",
                  path);
    step_ = header[1];
    output_index_ = header[2];
    model_.load(in, dir_, output_index_);
    has_checkpoint_ = true;
  }

  // The boundaries' motion keys of the case restarted with against those of the run that wrote the
  // checkpoint (its case.toml, read before it is rewritten): a changed end still to come reaches the
  // loaded grains, a change of the past is an error (grain_model.hpp).
  void apply_restart_motions() {
    const ModelState m = model_.state();
    if (!m.grains_2d && !m.grains_3d) return;
    Case before;
    config::parse_file(dir_ + "/case.toml", before);
    if (m.grains_2d)
      sim::apply_restart_motions(before, case_, *m.grains_2d);
    else
      sim::apply_restart_motions(before, case_, *m.grains_3d);
  }

  RunModel& model_;
  const Case& case_;
  const RunSettings& settings_;
  std::string dir_;
  bool writer_ = true;  // MPI rank 0 (or no MPI)
  std::optional<io::MonitorWriter> monitors_;
  std::vector<io::PvdCollection> series_;
  std::vector<double> row_;
  long step_ = 0, output_index_ = 0;
  bool has_checkpoint_ = false;
  bool restarted_ = false;  // resume(): case_.source is dir/case.toml, not the case file the run was started from
  std::uint64_t log_opening_ = 0;  // log::open_file's number for dir/log.txt (0: not opened)
  // Restart: the case restarted with, to write as case.toml (case_pending_: not written yet).
  std::string pending_case_text_;
  bool case_pending_ = false;
  Case checkpoint_case_;  // a restart's: the case its checkpoint was written with (dir/case.toml, before the --set)
};

}  // namespace

RunSummary run_loop(RunModel& model, const Case& c, const RunSettings& settings, bool restart) {
  Loop loop(model, c, settings);
  if (restart)
    loop.resume();
  else
    loop.start();
  return loop.run();
}

// A RunLoop (a Python Simulation) closes its log.txt when closed or destroyed, also when its constructor threw
// after opening it: a later run or refused restart in the same process writes nothing there, as in the CLI's.
struct RunLoop::Impl {
  Impl(RunModel& model, const Case& c, const RunSettings& settings) : loop(model, c, settings) {}
  ~Impl() { loop.close_log(); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  Loop loop;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  long steps_done = 0;
};

RunLoop::RunLoop(RunModel& model, const Case& c, const RunSettings& settings, bool restart)
    : impl_(std::make_unique<Impl>(model, c, settings)) {
  if (restart)
    impl_->loop.resume();
  else
    impl_->loop.start();
}

RunLoop::~RunLoop() = default;

long RunLoop::step_index() const { return impl_->loop.step_index(); }
long RunLoop::n_steps() const { return impl_->loop.n_total(); }
bool RunLoop::finished() const { return step_index() >= n_steps(); }

std::string RunLoop::step() {
  if (finished()) throw Error("the run has reached its last step", "time.end", "raise time.end to run further");
  std::string note = impl_->loop.step();
  ++impl_->steps_done;
  return note;
}

long RunLoop::run_to(long last) {
  const long n = impl_->loop.run_to(last);
  impl_->steps_done += n;
  return n;
}

void RunLoop::write_fields() { impl_->loop.write_extra_fields(); }
void RunLoop::write_checkpoint() { impl_->loop.write_extra_checkpoint(); }
RunSummary RunLoop::close() {
  RunSummary s = impl_->loop.summary(impl_->start, impl_->steps_done);
  impl_->loop.close_log();
  return s;
}

}  // namespace grainflow::sim
