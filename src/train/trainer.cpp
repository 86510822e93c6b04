// The training loop state machine over one or more parallel envs.
#include "snake_rl/train/trainer.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <thread>

#include "snake_rl/common/serialization.h"

namespace snake_rl::train
{
namespace
{
constexpr size_t kRecentWindow = 100;

/// Whether a step counter that went from `before` to `after` passed a multiple of `every`.
bool crossed(uint64_t before, uint64_t after, uint64_t every)
{
  return every > 0 && before / every != after / every;
}

std::vector<env::EnvPtr> single(env::EnvPtr env)
{
  std::vector<env::EnvPtr> v;
  v.push_back(std::move(env));
  return v;
}

bool sameSpace(const env::Space& a, const env::Space& b)
{
  return a.kind == b.kind && a.n == b.n && a.low.size() == b.low.size() && (a.low.array() == b.low.array()).all() &&
         (a.high.array() == b.high.array()).all();
}
}  // namespace

Trainer::~Trainer()
{
  if (agent_)
    agent_->setWorkerPool(nullptr);  // the pool goes first
}

int resolvedThreads(const TrainerConfig& config, int agent_threads)
{
  if (config.threads > 0)
    return config.threads;
  const int hw = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  return std::max(1, std::min(std::max(config.num_envs, agent_threads), hw));
}

Trainer::Trainer(env::EnvPtr env, env::EnvPtr eval_env, rl::AgentPtr agent, TrainerConfig config, uint64_t seed,
                 uint64_t eval_seed)
  : Trainer(single(std::move(env)), single(std::move(eval_env)), std::move(agent), config, seed, eval_seed)
{
}

Trainer::Trainer(std::vector<env::EnvPtr> envs, std::vector<env::EnvPtr> eval_envs, rl::AgentPtr agent,
                 TrainerConfig config, uint64_t seed, uint64_t eval_seed)
  : envs_(std::move(envs)),
    eval_envs_(std::move(eval_envs)),
    agent_(std::move(agent)),
    config_(config),
    seed_(seed),
    eval_seed_(eval_seed)
{
  if (envs_.empty() || eval_envs_.empty() || !agent_ ||
      std::any_of(envs_.begin(), envs_.end(), [](const env::EnvPtr& e) { return !e; }) ||
      std::any_of(eval_envs_.begin(), eval_envs_.end(), [](const env::EnvPtr& e) { return !e; }))
    throw InvalidArgument("Trainer: env, eval env and agent must all be given");
  if (config_.eval_episodes < 0)
    throw InvalidArgument("Trainer: eval_episodes must be >= 0");
  if (config_.eval_max_episode_steps == 0)
    throw ConfigError("trainer.eval_max_episode_steps: must be >= 1 (it bounds every evaluation episode)");
  if (config_.num_envs < 1 || config_.num_envs > rl::kMaxParallelEnvs)
    throw ConfigError("trainer.num_envs: must lie in [1, " + std::to_string(rl::kMaxParallelEnvs) + "], got " +
                      std::to_string(config_.num_envs));
  if (config_.threads < 0)
    throw ConfigError("trainer.threads: must be >= 0 (0: one per env), got " + std::to_string(config_.threads));
  if (static_cast<int>(envs_.size()) != config_.num_envs)
    throw InvalidArgument("Trainer: " + std::to_string(envs_.size()) + " training envs for trainer.num_envs " +
                          std::to_string(config_.num_envs));
  for (const auto& group : {&envs_, &eval_envs_})
    for (const auto& e : *group)
      if (!sameSpace(e->observationSpace(), envs_.front()->observationSpace()) ||
          !sameSpace(e->actionSpace(), envs_.front()->actionSpace()))
        throw InvalidArgument("Trainer: env '" + e->name() + "' has other spaces than '" + envs_.front()->name() + "'");
  agent_->setParallelEnvs(config_.num_envs);
  state_.envs.resize(envs_.size());
  const int threads = resolvedThreads(config_, agent_->usefulThreads());
  if (threads > 1)
    pool_ = std::make_unique<WorkerPool>(threads);
  agent_->setWorkerPool(pool_.get());

  const auto n = static_cast<Eigen::Index>(envs_.size());
  const int obs_dim = envs_.front()->observationSpace().dim();
  batch_.obs.setZero(obs_dim, n);
  batch_.next_obs.setZero(obs_dim, n);
  batch_.rewards.setZero(n);
  batch_.terminated.assign(envs_.size(), 0);
  batch_.truncated.assign(envs_.size(), 0);
  batch_.interrupted.assign(envs_.size(), 0);
  results_.resize(envs_.size());
  begun_.assign(envs_.size(), 0);
  action_.setZero(envs_.front()->actionSpace().dim());
}

bool Trainer::done() const
{
  if (config_.total_steps > 0 && state_.step >= config_.total_steps)
    return true;
  if (config_.total_episodes > 0 && state_.episode >= config_.total_episodes)
    return true;
  return config_.total_steps == 0 && config_.total_episodes == 0;
}

void Trainer::markInterrupted(size_t i)
{
  results_[i] = env::StepResult{};
  results_[i].interrupted = true;
}

void Trainer::stepEnv(size_t i)
{
  const Eigen::VectorXd action = batch_.actions.col(static_cast<Eigen::Index>(i));
  try
  {
    results_[i] = envs_[i]->step(action);
  }
  catch (const EnvUnavailable&)
  {
    markInterrupted(i);
  }
}

void Trainer::stepEnvs()
{
  const size_t n = envs_.size();
  // Envs that wait on other processes (sims over ROS) all get their action before any answer is awaited, so
  // their round trips overlap on this thread; the rest step on the pool (or here) as usual.
  size_t begun = 0;  // split-phase steps in flight
  size_t local = 0;  // envs that step here or on the pool
  std::fill(begun_.begin(), begun_.end(), 0);
  try
  {
    for (size_t i = 0; i < n; ++i)
    {
      action_ = batch_.actions.col(static_cast<Eigen::Index>(i));
      try
      {
        begun_[i] = envs_[i]->beginStep(action_) ? 1 : 0;
      }
      catch (const EnvUnavailable&)
      {
        markInterrupted(i);
        begun_[i] = 2;  // done: interrupted
      }
      begun += begun_[i] == 1 ? 1 : 0;
      local += begun_[i] == 0 ? 1 : 0;
    }
  }
  catch (...)
  {
    // A bad action: end what was begun (the run fails with the exception, the envs stay usable).
    for (size_t i = 0; i < n; ++i)
      if (begun_[i] == 1)
        try
        {
          envs_[i]->endStep();
        }
        catch (...)
        {
        }
    throw;
  }
  if (local > 0)
  {
    const auto step_local = [this](size_t i)
    {
      if (begun_[i] == 0)
        stepEnv(i);
    };
    if (pool_ && local > 1)
      pool_->run(n, step_local);
    else
      for (size_t i = 0; i < n; ++i)
        step_local(i);
  }
  for (size_t i = 0; i < n && begun > 0; ++i)
  {
    if (begun_[i] != 1)
      continue;
    try
    {
      results_[i] = envs_[i]->endStep();
    }
    catch (const EnvUnavailable&)
    {
      markInterrupted(i);
    }
  }
}

bool Trainer::step()
{
  if (done())
    return false;
  const size_t n = envs_.size();
  // Resets come first and one by one: an env that cannot reset (EnvUnavailable) leaves every later one and the
  // agent untouched, so the caller may simply call step() again.
  for (size_t i = 0; i < n; ++i)
  {
    EnvSlot& slot = state_.envs[i];
    if (!slot.need_reset)
      continue;
    slot.obs = slot.seeded ? envs_[i]->reset() : envs_[i]->reset(seed_ + i);
    slot.seeded = true;
    slot.need_reset = false;
    slot.episode_return = 0.0;
    slot.episode_length = 0;
    agent_->episodeStart(static_cast<int>(i));
  }
  for (size_t i = 0; i < n; ++i)
    batch_.obs.col(static_cast<Eigen::Index>(i)) = state_.envs[i].obs;
  batch_.actions = agent_->act(batch_.obs);
  stepEnvs();

  for (size_t i = 0; i < n; ++i)
  {
    const env::StepResult& r = results_[i];
    const auto c = static_cast<Eigen::Index>(i);
    batch_.interrupted[i] = r.interrupted ? 1 : 0;
    batch_.terminated[i] = !r.interrupted && r.terminated ? 1 : 0;
    batch_.truncated[i] = !r.interrupted && r.truncated ? 1 : 0;
    batch_.rewards[c] = r.interrupted ? 0.0 : r.reward;
    if (r.interrupted)
      batch_.next_obs.col(c) = state_.envs[i].obs;
    else
      batch_.next_obs.col(c) = r.observation;
  }
  agent_->observe(batch_);

  const uint64_t before = state_.step;
  for (size_t i = 0; i < n; ++i)
  {
    EnvSlot& slot = state_.envs[i];
    env::StepResult& r = results_[i];
    if (r.interrupted)
    {
      // The episode in flight is broken: not logged, not counted; the env starts afresh.
      ++state_.interrupted_episodes;
      slot.need_reset = true;
      continue;
    }
    slot.obs = std::move(r.observation);
    slot.episode_return += r.reward;
    ++slot.episode_length;
    ++state_.step;
    if (r.terminated || r.truncated)
      finishEpisode(slot, r.terminated, r.truncated);
  }

  if (crossed(before, state_.step, config_.eval_every) && config_.eval_episodes > 0)
  {
    EvalResult result = evaluate(config_.eval_episodes, true);
    if (result.interrupted)
      return !done();  // the owner stops; the checkpoint it writes is at this step, past this evaluation
    ++state_.evaluations;
    if (result.mean_return > state_.best_eval_return)
    {
      result.best = true;
      state_.best_eval_return = result.mean_return;
      state_.best_eval_step = result.step;
    }
    last_evaluation_ = result;
    if (on_evaluation)
      on_evaluation(result);
  }
  if (crossed(before, state_.step, config_.checkpoint_every) && on_checkpoint_due)
    on_checkpoint_due(state_.step);
  return !done();
}

void Trainer::run(const std::function<bool()>& should_stop)
{
  while (!done())
  {
    if (should_stop && should_stop())
      return;
    step();
  }
}

void Trainer::finishEpisode(EnvSlot& slot, bool terminated, bool truncated)
{
  ++state_.episode;
  state_.recent_returns.push_back(slot.episode_return);
  if (state_.recent_returns.size() > kRecentWindow)
    state_.recent_returns.pop_front();
  slot.need_reset = true;
  if (on_episode)
  {
    EpisodeRecord rec;
    rec.episode = state_.episode;
    rec.step = state_.step;
    rec.episode_return = slot.episode_return;
    rec.length = slot.episode_length;
    rec.terminated = terminated;
    rec.truncated = truncated;
    on_episode(rec);
  }
}

double Trainer::meanRecentReturn() const
{
  if (state_.recent_returns.empty())
    return std::nan("");
  return std::accumulate(state_.recent_returns.begin(), state_.recent_returns.end(), 0.0) /
         static_cast<double>(state_.recent_returns.size());
}

EvalResult Trainer::evaluate(int episodes, bool deterministic)
{
  if (episodes <= 0)
    throw InvalidArgument("evaluate: episodes must be positive, got " + std::to_string(episodes));
  EvalResult result;
  result.step = state_.step;
  result.returns.assign(static_cast<size_t>(episodes), 0.0);
  result.lengths.assign(static_cast<size_t>(episodes), 0);

  // Several episodes at once only where that cannot change a number: deterministic actions that are a pure
  // function of the observation. The agent acts on this thread; the envs step on the pool.
  size_t m = 1;
  if (deterministic && agent_->interleavedEvaluation() && pool_)
    m = std::min({eval_envs_.size(), static_cast<size_t>(episodes), static_cast<size_t>(pool_->threads())});
  std::vector<int> current(m, -1);  // the episode each evaluation env runs, -1: none
  std::vector<Eigen::VectorXd> obs(m);
  std::vector<Eigen::VectorXd> actions(m);
  Eigen::MatrixXd eval_obs;
  std::vector<env::StepResult> results(m);
  int next = 0;
  const auto start = [&](size_t j)
  {
    current[j] = next < episodes ? next++ : -1;
    if (current[j] >= 0)
    {
      obs[j] = eval_envs_[j]->reset(eval_seed_ + static_cast<uint64_t>(current[j]));
      agent_->evaluationEpisodeStart();
    }
  };
  // Before the first resets: a reset hands out the goal task's first target.
  for (const env::EnvPtr& e : eval_envs_)
    e->clearTaskMetrics();
  for (size_t j = 0; j < m; ++j)
    start(j);
  std::vector<size_t> active;
  for (;;)
  {
    active.clear();
    for (size_t j = 0; j < m; ++j)
      if (current[j] >= 0)
        active.push_back(j);
    if (active.empty())
      break;
    if (should_stop && should_stop())
    {
      result.interrupted = true;
      break;
    }
    // One predict() for every env in an episode (one column each).
    eval_obs.resize(obs[active[0]].size(), static_cast<Eigen::Index>(active.size()));
    for (size_t k = 0; k < active.size(); ++k)
      eval_obs.col(static_cast<Eigen::Index>(k)) = obs[active[k]];
    const Eigen::MatrixXd predicted = agent_->predict(eval_obs, !deterministic);
    for (size_t k = 0; k < active.size(); ++k)
      actions[active[k]] = predicted.col(static_cast<Eigen::Index>(k));
    const auto step_one = [&](size_t k)
    {
      const size_t j = active[k];
      results[j] = eval_envs_[j]->step(actions[j]);
    };
    if (active.size() > 1)
      pool_->run(active.size(), step_one);
    else
      step_one(0);
    for (size_t j : active)
    {
      const env::StepResult& r = results[j];
      const auto k = static_cast<size_t>(current[j]);
      result.returns[k] += r.reward;
      ++result.lengths[k];
      obs[j] = r.observation;
      const bool cut = result.lengths[k] >= config_.eval_max_episode_steps;
      if (cut && !(r.terminated || r.truncated || r.interrupted))
        ++result.cut_episodes;
      if (r.terminated || r.truncated || r.interrupted || cut)
        start(j);
    }
  }
  if (result.interrupted)
  {
    // Only the episodes that ended count.
    std::vector<double> finished;
    std::vector<uint64_t> lengths;
    for (size_t k = 0; k < result.returns.size(); ++k)
      if (static_cast<int>(k) < next && std::find(current.begin(), current.end(), static_cast<int>(k)) == current.end())
      {
        finished.push_back(result.returns[k]);
        lengths.push_back(result.lengths[k]);
      }
    result.returns = std::move(finished);
    result.lengths = std::move(lengths);
    if (result.returns.empty())
      return result;
  }
  for (const env::EnvPtr& e : eval_envs_)
    if (const env::TaskMetrics* metrics = e->taskMetrics())
      result.task.add(*metrics);
  const double n = static_cast<double>(result.returns.size());
  result.mean_return = std::accumulate(result.returns.begin(), result.returns.end(), 0.0) / n;
  double var = 0.0;
  for (double x : result.returns)
    var += (x - result.mean_return) * (x - result.mean_return);
  result.std_return = std::sqrt(var / n);
  return result;
}

void Trainer::save(BinaryWriter& out, bool include_replay) const
{
  out.writeTag("trainer");
  out.write<uint64_t>(seed_);
  out.write<uint64_t>(eval_seed_);
  out.write<uint64_t>(state_.step);
  out.write<uint64_t>(state_.episode);
  out.write<uint64_t>(state_.evaluations);
  out.write<uint64_t>(state_.interrupted_episodes);
  out.writeVector(std::vector<double>(state_.recent_returns.begin(), state_.recent_returns.end()));
  out.write<uint32_t>(static_cast<uint32_t>(envs_.size()));
  for (size_t i = 0; i < envs_.size(); ++i)
  {
    const EnvSlot& slot = state_.envs[i];
    out.writeTag("env");
    out.write<uint8_t>(slot.need_reset);
    out.write<uint8_t>(slot.seeded);
    out.writeMatrix(slot.obs);
    out.write<double>(slot.episode_return);
    out.write<uint64_t>(slot.episode_length);
    // Length-prefixed, so a reader that needs only the agent can skip it (format 3).
    BinaryWriter env_state;
    envs_[i]->saveState(env_state);
    out.writeTag("env_state");
    out.writeString(env_state.release());
  }
  // Optional on reading: checkpoints written before best.ckpt existed go from the envs straight to "agent".
  out.writeTag("best_eval");
  out.write<double>(state_.best_eval_return);
  out.write<uint64_t>(state_.best_eval_step);
  out.writeTag("agent");
  agent_->save(out, rl::SaveOptions{config_.save_replay && include_replay});
}

namespace
{
/// Reads a checkpoint's trainer section up to its "agent" tag into `s`. `env_state(i, slot, in)` handles
/// training env i's saved state: it is called with the reader at the env's state, and must consume it (format 3
/// and later wrap the state in a string, format 2 stores it inline in the env's own layout). `expected_envs`: the
/// number of training envs the reader needs, or 0 for any.
template <class EnvState>
void readTrainerSection(BinaryReader& in, TrainerState& s, uint64_t& seed, uint64_t& eval_seed, size_t expected_envs,
                        const EnvState& env_state)
{
  in.expectTag("trainer");
  seed = in.read<uint64_t>();
  eval_seed = in.read<uint64_t>();
  s.step = in.read<uint64_t>();
  s.episode = in.read<uint64_t>();
  s.evaluations = in.read<uint64_t>();
  s.interrupted_episodes = in.read<uint64_t>();
  const auto recent = in.readVector<double>();
  s.recent_returns.assign(recent.begin(), recent.end());
  const auto n = in.read<uint32_t>();
  if (expected_envs > 0 && n != expected_envs)
    in.fail("the checkpoint has " + std::to_string(n) + " training envs, this run " + std::to_string(expected_envs) +
            " (trainer.num_envs)");
  s.envs.resize(n);
  for (size_t i = 0; i < n; ++i)
  {
    EnvSlot& slot = s.envs[i];
    in.expectTag("env");
    slot.need_reset = in.read<uint8_t>() != 0;
    slot.seeded = in.read<uint8_t>() != 0;
    in.readMatrix(slot.obs, true);
    slot.episode_return = in.read<double>();
    slot.episode_length = in.read<uint64_t>();
    env_state(i, slot, in);
  }
  if (in.readTagIf("best_eval"))
  {
    s.best_eval_return = in.read<double>();
    s.best_eval_step = in.read<uint64_t>();
    if (std::isnan(s.best_eval_return) || s.best_eval_step > s.step)
      in.fail("the best evaluation (" + std::to_string(s.best_eval_return) + " at step " +
              std::to_string(s.best_eval_step) + ") is not one of this run's first " + std::to_string(s.step) +
              " steps");
  }
  in.expectTag("agent");
}
}  // namespace

void Trainer::load(BinaryReader& in, bool skip_env_states)
{
  TrainerState s;
  uint64_t seed = 0;
  uint64_t eval_seed = 0;
  readTrainerSection(in, s, seed, eval_seed, envs_.size(),
                     [&](size_t i, EnvSlot& slot, BinaryReader& r)
                     {
                       if (!slot.need_reset && slot.obs.size() != envs_[i]->observationSpace().dim())
                         r.fail("env " + std::to_string(i) + "'s observation has " + std::to_string(slot.obs.size()) +
                                " entries, the env has " + std::to_string(envs_[i]->observationSpace().dim()));
                       if (!r.readTagIf("env_state"))
                       {
                         envs_[i]->loadState(r);  // format 2: inline, in the env's own layout
                         return;
                       }
                       const std::string bytes = r.readString();
                       if (skip_env_states)
                       {
                         slot.need_reset = true;  // the env is not the one that saved it: start afresh
                         slot.seeded = false;
                         return;
                       }
                       BinaryReader env_in(bytes, "env " + std::to_string(i) + "'s state");
                       envs_[i]->loadState(env_in);
                       if (!env_in.atEnd())
                         r.fail("env " + std::to_string(i) + "'s state has " + std::to_string(env_in.remaining()) +
                                " bytes its env did not read");
                     });
  agent_->load(in);
  seed_ = seed;
  eval_seed_ = eval_seed;
  state_ = std::move(s);
}

void Trainer::loadAgentOnly(BinaryReader& in, rl::Agent& agent, env::Env& scratch_env)
{
  TrainerState s;
  uint64_t seed = 0;
  uint64_t eval_seed = 0;
  readTrainerSection(in, s, seed, eval_seed, 0,
                     [&](size_t /*i*/, EnvSlot& /*slot*/, BinaryReader& r)
                     {
                       if (r.readTagIf("env_state"))
                         r.readString();  // skipped
                       else
                         scratch_env.loadState(r);  // format 2: only the env can tell where its state ends
                     });
  agent.load(in);
}

}  // namespace snake_rl::train
