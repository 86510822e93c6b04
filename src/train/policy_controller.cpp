// The policy node's lifecycle state machine (ROS-free): which call fits which state, and the run it owns.
#include "snake_rl/train/policy_controller.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <exception>
#include <filesystem>
#include <limits>
#include <sstream>
#include <utility>

#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/train/run_directory.h"

namespace snake_rl::train
{
namespace fs = std::filesystem;

std::string toString(PolicyState state)
{
  switch (state)
  {
    case PolicyState::Idle:
      return "idle";
    case PolicyState::WaitingForSim:
      return "waiting_for_sim";
    case PolicyState::Training:
      return "training";
    case PolicyState::Paused:
      return "paused";
    case PolicyState::Evaluating:
      return "evaluating";
    case PolicyState::Done:
      return "done";
    case PolicyState::Deploying:
      return "deploying";
    case PolicyState::Error:
      return "error";
  }
  return "unknown";
}

PolicyController::PolicyController(ControllerOptions options) : options_(std::move(options))
{
  refreshStatus();
}

PolicyController::~PolicyController() = default;

ControlResult PolicyController::refuse(const std::string& what) const
{
  std::string message = "cannot " + what + " while " + toString(state_);
  if (state_ == PolicyState::Error && !error_.empty())
    message += " (" + error_ + ")";
  return {false, message};
}

std::string PolicyController::makeRunId(const std::string& algorithm, uint64_t seed) const
{
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%d_%H%M%S", &tm);
  const std::string base = algorithm + "_" + stamp + "_seed" + std::to_string(seed);
  // Two starts in the same second (tests, scripts) must not share a directory.
  std::string id = base;
  for (int k = 2; fs::exists(fs::path(options_.run_dir_root) / id); ++k)
    id = base + "_" + std::to_string(k);
  return id;
}

void PolicyController::hookTrainer()
{
  // Chain onto the session's hook (it writes episodes.csv); the session re-attaches its own after a load.
  Trainer& trainer = session_->trainer();
  auto log = trainer.on_episode;
  trainer.on_episode = [this, log](const EpisodeRecord& rec)
  {
    if (log)
      log(rec);
    last_return_ = rec.episode_return;
    refreshStatus();
    if (on_episode)
      on_episode(rec);
  };
  // Checked at every env step of an evaluation (periodic, final or asked for).
  trainer.should_stop = [this] { return interruptNow(true); };
}

bool PolicyController::interruptNow(bool evaluation) const
{
  const Request r = request_.load();
  if (r == Request::Stop || (r == Request::Pause && !evaluation))
    return true;
  return abort_ && abort_();
}

ControlResult PolicyController::requestPause()
{
  const PolicyState s = state_.load();
  if (s != PolicyState::Training && s != PolicyState::WaitingForSim && s != PolicyState::Evaluating)
    return refuse("pause");
  Request expected = Request::None;
  if (!request_.compare_exchange_strong(expected, Request::Pause) && expected == Request::Stop)
    return {true, "a stop is pending already"};
  return {true, "pause requested"};
}

ControlResult PolicyController::requestStop()
{
  const PolicyState s = state_.load();
  if (s == PolicyState::Idle || s == PolicyState::Deploying)
    return refuse("stop");
  request_.store(Request::Stop);
  return {true, "stop requested"};
}

ControlResult PolicyController::applyPendingRequest()
{
  const RefreshOnExit refresh{*this};
  Request r = request_.load();
  // A stop clears its request only once done, so get_status says `stopping` through its checkpoint save; a pause
  // is taken off at once (unless a stop replaced it meanwhile).
  if (r == Request::Pause && !request_.compare_exchange_strong(r, Request::None) && r != Request::Stop)
    return {true, ""};
  if (r == Request::Stop)
  {
    ControlResult result = stop();
    Request expected = Request::Stop;
    request_.compare_exchange_strong(expected, Request::None);  // a refused stop's request too
    return result;
  }
  if (r == Request::Pause)
  {
    if (state_ == PolicyState::Training || state_ == PolicyState::WaitingForSim)
      return pause();
    return {false, "the pause requested is dropped: the run is " + toString(state_) + " now"};
  }
  return {true, ""};
}

ControlResult PolicyController::start(const StartRequest& request)
{
  const RefreshOnExit refresh{*this};
  if (state_ != PolicyState::Idle && state_ != PolicyState::Done && state_ != PolicyState::Error)
    return refuse("start");
  if (options_.env != "inprocess" && options_.env != "ros")
    return {false, "unknown env '" + options_.env + "' (known: inprocess, ros)"};
  if (options_.env == "ros" && !options_.env_factory)
    return {false, "env 'ros' needs an env factory (the policy node provides it)"};
  if (!request.resume_checkpoint.empty() && !fs::is_regular_file(request.resume_checkpoint))
    return {false, "resume_checkpoint '" + request.resume_checkpoint + "' is not an existing file"};

  SessionOptions o;
  o.algorithm = request.algorithm.empty() ? options_.algorithm : request.algorithm;
  o.env = options_.task;
  o.config_path = options_.config_path;
  o.config_text = request.config_text;
  const uint64_t total = request.total_steps > 0 ? request.total_steps : options_.total_steps;
  if (total > 0)
    o.total_steps = total;
  const int64_t seed = request.seed >= 0 ? request.seed : options_.seed;
  o.seed = static_cast<uint64_t>(seed < 0 ? 0 : seed);
  o.resume = request.resume_checkpoint;
  if (options_.num_envs > 0)
    o.overrides.push_back("trainer.num_envs=" + std::to_string(options_.num_envs));
  if (options_.env == "ros")
    o.env_factory = options_.env_factory;
  if (!o.resume.empty())
    o.algorithm = request.algorithm;  // empty: whatever the checkpoint holds
  const std::string id = makeRunId(o.algorithm.empty() ? "resumed" : o.algorithm, o.seed);
  o.out = (fs::path(options_.run_dir_root) / id).string();

  std::unique_ptr<Session> session;
  try
  {
    session = std::make_unique<Session>(o);
  }
  catch (const std::exception& e)
  {
    // Nothing changed: the previous run (done or errored) stays inspectable.
    std::error_code ec;
    fs::remove_all(o.out, ec);  // a half-written directory of a run that never started
    return {false, std::string("start failed: ") + e.what()};
  }
  session_ = std::move(session);
  run_id_ = id;
  run_dir_ = o.out;
  algorithm_ = session_->spec().algorithm;
  error_.clear();
  summary_ = RunSummary{};
  last_return_ = 0.0;
  run_start_ = Clock::now();
  training_seconds_ = 0.0;
  trained_steps_ = 0;
  hookTrainer();
  state_ = PolicyState::Training;
  return {true, "training " + algorithm_ + " for " + std::to_string(session_->trainer().config().total_steps) +
                    " steps in " + run_dir_};
}

ControlResult PolicyController::pause()
{
  const RefreshOnExit refresh{*this};
  if (state_ != PolicyState::Training && state_ != PolicyState::WaitingForSim)
    return refuse("pause");
  Request pending = Request::Pause;
  request_.compare_exchange_strong(pending, Request::None);  // done, whoever asked
  state_ = PolicyState::Paused;
  return {true, "paused at step " + std::to_string(session_->trainer().state().step)};
}

ControlResult PolicyController::resume()
{
  const RefreshOnExit refresh{*this};
  if (state_ != PolicyState::Paused)
    return refuse("resume");
  state_ = PolicyState::Training;
  return {true, "resumed at step " + std::to_string(session_->trainer().state().step)};
}

ControlResult PolicyController::stop()
{
  const RefreshOnExit refresh{*this};
  if (!hasRun() || state_ == PolicyState::Evaluating)
    return refuse("stop");
  // A pending pause or stop is moot once stopped. The request goes last (before the status refresh), after the
  // state: a status() that still sees it says `stopping`, one that does not sees the state it left.
  struct ClearRequest
  {
    std::atomic<Request>& request;
    ~ClearRequest() { request.store(Request::None); }
  } const clear{request_};
  std::string message = "stopped run " + run_id_;
  if (state_ == PolicyState::Training || state_ == PolicyState::Paused || state_ == PolicyState::WaitingForSim)
  {
    try
    {
      message += "; checkpoint " + session_->saveCheckpoint("stopped");
    }
    catch (const std::exception& e)
    {
      // Stopping must always work; the failure is reported, not fatal.
      message += std::string("; could not save a checkpoint: ") + e.what();
    }
  }
  session_.reset();
  state_ = PolicyState::Idle;
  return {true, message};
}

ControlResult PolicyController::saveCheckpoint(const std::string& name, std::string* path)
{
  if (state_ != PolicyState::Training && state_ != PolicyState::Paused && state_ != PolicyState::Done &&
      state_ != PolicyState::WaitingForSim)
    return refuse("save a checkpoint");
  if (!isSafeName(name))
    return {false,
            "checkpoint name '" + name + "' must be a plain file name inside the run directory (no '/', not '..')"};
  try
  {
    const std::string written = session_->saveCheckpoint(name);
    if (path)
      *path = written;
    return {true, "saved " + written};
  }
  catch (const std::exception& e)
  {
    return {false, std::string("save failed: ") + e.what()};
  }
}

ControlResult PolicyController::interrupt(const std::string& why, std::string* path)
{
  const RefreshOnExit refresh{*this};
  if (state_ != PolicyState::Training && state_ != PolicyState::Paused && state_ != PolicyState::WaitingForSim)
    return {true, "nothing to save (" + toString(state_) + ")"};
  std::string written;
  ControlResult saved = saveCheckpoint("interrupted", &written);
  std::ostringstream y;
  y << "# written by snake_policy when the run ended\n";
  y << "run_id: " << run_id_ << "\n";
  y << "state: interrupted\n";
  y << "signal: " << why << "\n";
  y << "step: " << session_->trainer().state().step << "\n";
  y << "episodes: " << session_->trainer().state().episode << "\n";
  if (saved.success)
    y << "checkpoint: " << written << "\n";
  else
    y << "error: \"" << saved.message << "\"\n";
  try
  {
    writeFileAtomic((fs::path(run_dir_) / "result.yaml").string(), y.str());
  }
  catch (const std::exception&)
  {
    // The checkpoint is what matters; the message below says where it is.
  }
  if (path)
    *path = written;
  return saved;
}

ControlResult PolicyController::loadCheckpoint(const std::string& path)
{
  const RefreshOnExit refresh{*this};
  if (!hasRun() || state_ == PolicyState::Evaluating)
    return refuse("load a checkpoint");
  if (path.empty() || !fs::is_regular_file(path))
    return {false, "checkpoint '" + path + "' is not an existing file"};
  try
  {
    session_->loadCheckpoint(path);  // strong guarantee: on a throw the running trainer is untouched
  }
  catch (const std::exception& e)
  {
    return {false, std::string("load failed: ") + e.what()};
  }
  hookTrainer();
  std::string message = "loaded " + path + " (step " + std::to_string(session_->trainer().state().step) + ")";
  if ((state_ == PolicyState::Done && !session_->trainer().done()) || state_ == PolicyState::Error)
  {
    state_ = PolicyState::Paused;
    error_.clear();
    message += "; paused, call resume to continue";
  }
  return {true, message};
}

ControlResult PolicyController::evaluate(int episodes, bool deterministic, EvalResult* result)
{
  const RefreshOnExit refresh{*this};
  if (state_ != PolicyState::Training && state_ != PolicyState::Paused && state_ != PolicyState::Done &&
      state_ != PolicyState::WaitingForSim)
    return refuse("evaluate");
  if (episodes < 0 || episodes > 10000)
    return {false, "episodes must be in [0, 10000] (0: the config's eval_episodes), got " + std::to_string(episodes)};
  Trainer& trainer = session_->trainer();
  const int n = episodes > 0 ? episodes : std::max(1, trainer.config().eval_episodes);
  // Training is paused while the separate evaluation env runs (the call is synchronous) and resumes after.
  const PolicyState before = state_;
  state_ = PolicyState::Evaluating;
  try
  {
    const EvalResult r = trainer.evaluate(n, deterministic);
    state_ = before;
    if (r.interrupted)
      return {false, "evaluation aborted at step " + std::to_string(r.step) +
                         (request_ == Request::Stop ? ": a stop was requested" : ": the process is shutting down")};
    if (result)
      *result = r;
    return {true, "evaluated " + std::to_string(n) + (deterministic ? " deterministic" : " exploring") +
                      " episodes at step " + std::to_string(r.step) + ": mean " + std::to_string(r.mean_return) +
                      ", std " + std::to_string(r.std_return)};
  }
  catch (const std::exception& e)
  {
    state_ = before;
    return {false, std::string("evaluation failed: ") + e.what()};
  }
}

ControlResult PolicyController::stepFor(uint64_t max_steps, double max_seconds)
{
  const RefreshOnExit refresh{*this};
  if (state_ != PolicyState::Training && state_ != PolicyState::WaitingForSim)
    return refuse("train");
  Trainer& trainer = session_->trainer();
  const Clock::time_point t0 = Clock::now();
  const uint64_t step0 = trainer.state().step;
  const uint64_t interrupted0 = trainer.state().interrupted_episodes;
  try
  {
    for (uint64_t k = 0; k < max_steps && !trainer.done(); ++k)
    {
      // A request (or the owner's abort) ends the slice before the next step: the owner answers it.
      if (interruptNow(false))
        break;
      trainer.step();
      if (state_ == PolicyState::WaitingForSim && trainer.state().step > step0)
        state_ = PolicyState::Training;
      // The clock is cheap next to an env step + agent update, but a slice of several hundred steps only
      // needs a look every few of them.
      if ((k & 15) == 15 && std::chrono::duration<double>(Clock::now() - t0).count() >= max_seconds)
        break;
      // A step that lost an env (its episode dropped) ends the slice: the owner looks around before more waits.
      if (trainer.state().interrupted_episodes != interrupted0)
        break;
    }
  }
  catch (const EnvUnavailable& e)
  {
    // An env could not start its next episode: nothing changed, try again in the next slice.
    training_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
    trained_steps_ += trainer.state().step - step0;
    state_ = PolicyState::WaitingForSim;
    return {true, std::string("waiting for the simulator: ") + e.what()};
  }
  catch (const std::exception& e)
  {
    state_ = PolicyState::Error;
    error_ = e.what();
    const std::string message = "training failed at step " + std::to_string(trainer.state().step) + ": " + error_;
    writeResult(message);
    return {false, message};
  }
  training_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
  trained_steps_ += trainer.state().step - step0;
  if (!trainer.done())
    return {true, "step " + std::to_string(trainer.state().step)};

  try
  {
    // The final evaluation shows as evaluating; a stop (or the owner's abort) ends it, and the run stays training
    // with its budget spent: the stop saves it, or the next slice evaluates again.
    state_ = PolicyState::Evaluating;
    const EvalResult final_evaluation = session_->finish();
    state_ = PolicyState::Training;
    if (final_evaluation.interrupted)
      return {true, "the final evaluation was interrupted at step " + std::to_string(trainer.state().step)};
    summary_.evaluation = final_evaluation;
    summary_.run_id = run_id_;
    summary_.run_dir = run_dir_;
    summary_.checkpoint = (fs::path(run_dir_) / "checkpoints" / "final.ckpt").string();
  }
  catch (const std::exception& e)
  {
    state_ = PolicyState::Error;
    error_ = std::string("final evaluation / checkpoint failed: ") + e.what();
    writeResult(error_);
    return {false, error_};
  }
  state_ = PolicyState::Done;
  writeResult("");
  if (on_done)
    on_done(summary_);
  return {true, "done at step " + std::to_string(trainer.state().step)};
}

PolicyStatus PolicyController::status() const
{
  PolicyStatus s;
  bool has_run = false;
  Clock::time_point start;
  {
    const std::lock_guard<std::mutex> lock(status_mutex_);
    s = status_;
    has_run = status_has_run_;
    start = status_start_;
  }
  // The state as of now (the worker sets it before a long call), the rest as of the last refresh.
  // The request before the state: stop() sets the state first and clears the request last.
  const Request r = request_.load();
  s.state = toString(state_);
  if (r == Request::Pause)
    s.state = "pausing";
  else if (r == Request::Stop)
    s.state = "stopping";
  if (has_run)
    s.elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  return s;
}

void PolicyController::refreshStatus()
{
  PolicyStatus s;
  s.run_id = run_id_;
  s.run_dir = run_dir_;
  s.algorithm = algorithm_;
  s.mean_return_100 = std::numeric_limits<double>::quiet_NaN();  // no episode yet
  if (!hasRun())
  {
    const std::lock_guard<std::mutex> lock(status_mutex_);
    status_ = s;
    status_has_run_ = false;
    return;
  }
  const Trainer& trainer = session_->trainer();
  s.step = trainer.state().step;
  s.total_steps = trainer.config().total_steps;
  s.episode = trainer.state().episode;
  s.last_return = last_return_;
  s.mean_return_100 = trainer.meanRecentReturn();
  s.steps_per_second = training_seconds_ > 0.0 ? static_cast<double>(trained_steps_) / training_seconds_ : 0.0;
  for (const auto& [name, value] : trainer.agent().metrics())
  {
    s.loss_names.push_back(name);
    s.loss_values.push_back(value);
  }
  const std::lock_guard<std::mutex> lock(status_mutex_);
  status_ = std::move(s);
  status_has_run_ = true;
  status_start_ = run_start_;
}

void PolicyController::writeResult(const std::string& error) const
{
  // Flat YAML a script can grep: `state: done` is the one success.
  std::ostringstream y;
  y.precision(17);
  y << "# written by snake_policy when the run ended\n";
  y << "run_id: " << run_id_ << "\n";
  y << "state: " << toString(state_) << "\n";
  y << "step: " << session_->trainer().state().step << "\n";
  y << "episodes: " << session_->trainer().state().episode << "\n";
  if (state_ == PolicyState::Done)
  {
    y << "final_mean_return: " << summary_.evaluation.mean_return << "\n";
    y << "final_std_return: " << summary_.evaluation.std_return << "\n";
    y << "final_episodes: " << summary_.evaluation.returns.size() << "\n";
    y << "checkpoint: " << summary_.checkpoint << "\n";
  }
  else
  {
    std::string one_line = error;
    std::replace(one_line.begin(), one_line.end(), '\n', ' ');
    std::replace(one_line.begin(), one_line.end(), '"', '\'');
    y << "error: \"" << one_line << "\"\n";
  }
  try
  {
    writeFileAtomic((fs::path(run_dir_) / "result.yaml").string(), y.str());
  }
  catch (const std::exception&)
  {
    // The run's own files say the same; a full disk must not turn a finished run into an error.
  }
}

std::string PolicyController::progressLine() const
{
  if (!hasRun())
    return "";
  return formatProgress(session_->trainer(), training_seconds_, trained_steps_);
}

}  // namespace snake_rl::train
