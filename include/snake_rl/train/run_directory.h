// The files a run writes: OUT/config.yaml (the effective config), OUT/episodes.csv, OUT/evaluations.csv,
// OUT/metrics.csv and OUT/checkpoints/. Rows are flushed as they are written, so a plot or a user can follow
// a live run.
#pragma once

#include <chrono>
#include <fstream>
#include <string>

#include "snake_rl/train/trainer.h"

namespace snake_rl::train
{
/// True for a plain file name inside a directory: not empty, no '/', not '.' or '..', no NUL.
bool isSafeName(const std::string& name);

class RunDirectory
{
public:
  /// Creates `out` (and parents) and `out/checkpoints`. An existing non-empty `out` is refused with an
  /// IoError unless `force` (then its CSV files are started afresh; other files are left alone).
  RunDirectory(const std::string& out, bool force);

  const std::string& path() const { return path_; }
  void writeConfig(const std::string& yaml) const;
  void logEpisode(const EpisodeRecord& rec);
  void logEvaluation(const EvalResult& result);
  /// The agent's training diagnostics (losses, Q values, KL, ...) at `step`, one `step,name,value` row each:
  /// long format, because which metrics exist depends on the algorithm and on whether it has updated yet.
  void logMetrics(uint64_t step, const rl::Metrics& metrics);

  /// OUT/checkpoints/<name>.ckpt; throws InvalidArgument unless isSafeName(name).
  std::string checkpointPath(const std::string& name) const;

  /// Seconds since the directory was opened (the `wall_s` column).
  double wallSeconds() const;

private:
  std::string path_;
  std::ofstream episodes_;
  std::ofstream evaluations_;
  std::ofstream metrics_;
  std::chrono::steady_clock::time_point start_;
};

/// What a progress line says: one function for the CLI's terminal line and the policy node's log line.
/// `elapsed` s and `steps_done` steps since the display started (for steps/s and the ETA).
/// "step 120000/300000 (40.0%)  4980 steps/s  ETA 0m36s  episodes 120  return(100) 251.3  eval 262.0"
std::string formatProgress(const Trainer& trainer, double elapsed, uint64_t steps_done);

/// The one-line terminal progress display: steps, steps/s, ETA, recent mean return. On a terminal it
/// redraws in place at most every `interval` seconds; otherwise (logs, CI) it prints a line every 10 s.
class ProgressLine
{
public:
  explicit ProgressLine(double interval, bool enabled = true);
  void update(const Trainer& trainer, bool force = false);
  void finish(const Trainer& trainer);

private:
  bool enabled_;
  bool tty_;
  double interval_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_;
  uint64_t start_step_ = 0;
  bool started_ = false;
};

}  // namespace snake_rl::train
