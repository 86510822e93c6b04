// Run directory files and the progress line.
#include "snake_rl/train/run_directory.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"

namespace snake_rl::train
{
namespace fs = std::filesystem;

bool isSafeName(const std::string& name)
{
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
         name.find('\0') == std::string::npos && name.size() < 200;
}

RunDirectory::RunDirectory(const std::string& out, bool force) : path_(out), start_(std::chrono::steady_clock::now())
{
  if (out.empty())
    throw InvalidArgument("output directory must not be empty");
  std::error_code ec;
  if (fs::exists(out, ec))
  {
    if (!fs::is_directory(out, ec))
      throw IoError("output '" + out + "' exists and is not a directory");
    if (!fs::is_empty(out, ec) && !force)
      throw IoError("output directory '" + out + "' exists and is not empty; choose another --out or pass --force");
  }
  fs::create_directories(fs::path(out) / "checkpoints", ec);
  if (ec)
    throw IoError("cannot create '" + out + "/checkpoints': " + ec.message());
  // What writes of an earlier process cut short (SIGKILL, power loss) left behind.
  removeStaleTemporaryFiles(out);
  removeStaleTemporaryFiles(out + "/checkpoints");
  episodes_.open(out + "/episodes.csv", std::ios::trunc);
  evaluations_.open(out + "/evaluations.csv", std::ios::trunc);
  metrics_.open(out + "/metrics.csv", std::ios::trunc);
  if (!episodes_ || !evaluations_ || !metrics_)
    throw IoError("cannot write CSV files in '" + out + "': " + std::strerror(errno));
  episodes_ << "episode,step,return,length,terminated,truncated,wall_s\n" << std::flush;
  evaluations_ << "step,mean_return,std_return,episodes,tracking_rmse_speed,tracking_rmse_yaw_rate,success_rate,"
                  "mean_time_to_goal,wall_s\n"
               << std::flush;
  metrics_ << "step,name,value\n" << std::flush;
}

void RunDirectory::writeConfig(const std::string& yaml) const
{
  writeFileAtomic(path_ + "/config.yaml", yaml);
}

double RunDirectory::wallSeconds() const
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void RunDirectory::logEpisode(const EpisodeRecord& rec)
{
  episodes_ << rec.episode << ',' << rec.step << ',' << std::setprecision(10) << rec.episode_return << ',' << rec.length
            << ',' << int(rec.terminated) << ',' << int(rec.truncated) << ',' << std::setprecision(6) << wallSeconds()
            << '\n'
            << std::flush;
}

void RunDirectory::logEvaluation(const EvalResult& result)
{
  evaluations_ << result.step << ',' << std::setprecision(10) << result.mean_return << ',' << result.std_return << ','
               << result.returns.size();
  // The task's measures, empty where the task has none (a CSV reader takes an empty field for a missing value).
  const env::TaskMetrics& t = result.task;
  const bool velocity = t.task == "velocity";
  const bool goal = t.task == "goal";
  const auto field = [this](bool has, double x)
  {
    evaluations_ << ',';
    if (has && std::isfinite(x))
      evaluations_ << std::setprecision(8) << x;
  };
  field(velocity, t.trackingRmseSpeed());
  field(velocity, t.trackingRmseYawRate());
  field(goal, t.successRate());
  field(goal, t.meanTimeToGoal());
  evaluations_ << ',' << std::setprecision(6) << wallSeconds() << '\n' << std::flush;
}

void RunDirectory::logMetrics(uint64_t step, const rl::Metrics& metrics)
{
  if (metrics.empty())
    return;
  for (const auto& [name, value] : metrics)
    metrics_ << step << ',' << name << ',' << std::setprecision(8) << value << '\n';
  metrics_ << std::flush;
}

std::string RunDirectory::checkpointPath(const std::string& name) const
{
  if (!isSafeName(name))
    throw InvalidArgument("checkpoint name '" + name + "' must be a plain file name inside the run directory");
  return path_ + "/checkpoints/" + name + ".ckpt";
}

std::string formatProgress(const Trainer& trainer, double elapsed, uint64_t steps_done)
{
  const uint64_t step = trainer.state().step;
  const double sps = elapsed > 0 ? static_cast<double>(steps_done) / elapsed : 0.0;
  const uint64_t total = trainer.config().total_steps;
  std::ostringstream line;
  line << "step " << step;
  if (total > 0)
    line << "/" << total << " (" << std::fixed << std::setprecision(1) << 100.0 * static_cast<double>(step) / total
         << "%)";
  line << std::fixed << std::setprecision(0) << "  " << sps << " steps/s";
  if (total > 0 && sps > 0)
  {
    const double eta = static_cast<double>(total - std::min(step, total)) / sps;
    line << "  ETA " << static_cast<int>(eta) / 60 << "m" << std::setw(2) << std::setfill('0')
         << static_cast<int>(eta) % 60 << "s" << std::setfill(' ');
  }
  line << "  episodes " << trainer.state().episode;
  const double mean = trainer.meanRecentReturn();
  if (!std::isnan(mean))
    line << std::setprecision(1) << "  return(100) " << mean;
  if (const auto& eval = trainer.lastEvaluation())
    line << std::setprecision(1) << "  eval " << eval->mean_return;
  return line.str();
}

ProgressLine::ProgressLine(double interval, bool enabled)
  : enabled_(enabled), tty_(::isatty(STDERR_FILENO) != 0), interval_(interval > 0 ? interval : 0.25)
{
}

void ProgressLine::update(const Trainer& trainer, bool force)
{
  if (!enabled_)
    return;
  const auto now = std::chrono::steady_clock::now();
  if (!started_)
  {
    started_ = true;
    start_ = last_ = now;
    start_step_ = trainer.state().step;
    return;
  }
  const double since = std::chrono::duration<double>(now - last_).count();
  if (!force && since < (tty_ ? interval_ : 10.0))
    return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const std::string line = formatProgress(trainer, elapsed, trainer.state().step - start_step_);
  if (tty_)
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  else
    std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}

void ProgressLine::finish(const Trainer& trainer)
{
  if (!enabled_)
    return;
  update(trainer, true);
  if (tty_)
    std::fprintf(stderr, "\n");
}

}  // namespace snake_rl::train
