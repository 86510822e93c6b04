// The training loop state machine.
#include "snake_rl/train/trainer.h"

#include <cmath>
#include <numeric>

#include "snake_rl/common/serialization.h"

namespace snake_rl::train
{
namespace
{
constexpr size_t kRecentWindow = 100;
}

Trainer::Trainer(env::EnvPtr env, env::EnvPtr eval_env, rl::AgentPtr agent, TrainerConfig config, uint64_t seed,
                 uint64_t eval_seed)
  : env_(std::move(env)),
    eval_env_(std::move(eval_env)),
    agent_(std::move(agent)),
    config_(std::move(config)),
    seed_(seed),
    eval_seed_(eval_seed)
{
  if (!env_ || !eval_env_ || !agent_)
    throw InvalidArgument("Trainer: env, eval env and agent must all be given");
  if (config_.eval_episodes < 0)
    throw InvalidArgument("Trainer: eval_episodes must be >= 0");
}

bool Trainer::done() const
{
  if (config_.total_steps > 0 && state_.step >= config_.total_steps)
    return true;
  if (config_.total_episodes > 0 && state_.episode >= config_.total_episodes)
    return true;
  return config_.total_steps == 0 && config_.total_episodes == 0;
}

bool Trainer::step()
{
  if (done())
    return false;
  if (state_.need_reset)
  {
    state_.obs = state_.seeded ? env_->reset() : env_->reset(seed_);
    state_.seeded = true;
    state_.need_reset = false;
    state_.episode_return = 0.0;
    state_.episode_length = 0;
    agent_->episodeStart();
  }
  const Eigen::VectorXd action = agent_->act(state_.obs, true);
  env::StepResult r = env_->step(action);
  agent_->observe(state_.obs, action, r.reward, r.observation, r.terminated, r.truncated);
  state_.obs = std::move(r.observation);
  state_.episode_return += r.reward;
  ++state_.episode_length;
  ++state_.step;
  if (r.terminated || r.truncated)
    finishEpisode(r.terminated, r.truncated);

  if (config_.eval_every > 0 && state_.step % config_.eval_every == 0 && config_.eval_episodes > 0)
  {
    const EvalResult result = evaluate(config_.eval_episodes, true);
    ++state_.evaluations;
    if (on_evaluation)
      on_evaluation(result);
  }
  if (config_.checkpoint_every > 0 && state_.step % config_.checkpoint_every == 0 && on_checkpoint_due)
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

void Trainer::finishEpisode(bool terminated, bool truncated)
{
  ++state_.episode;
  state_.recent_returns.push_back(state_.episode_return);
  if (state_.recent_returns.size() > kRecentWindow)
    state_.recent_returns.pop_front();
  state_.need_reset = true;
  if (on_episode)
  {
    EpisodeRecord rec;
    rec.episode = state_.episode;
    rec.step = state_.step;
    rec.episode_return = state_.episode_return;
    rec.length = state_.episode_length;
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
  for (int k = 0; k < episodes; ++k)
  {
    Eigen::VectorXd obs = eval_env_->reset(eval_seed_ + static_cast<uint64_t>(k));
    agent_->evaluationEpisodeStart();
    double ret = 0.0;
    uint64_t len = 0;
    for (;;)
    {
      const Eigen::VectorXd action = agent_->act(obs, !deterministic);
      env::StepResult r = eval_env_->step(action);
      ret += r.reward;
      ++len;
      obs = std::move(r.observation);
      if (r.terminated || r.truncated)
        break;
    }
    result.returns.push_back(ret);
    result.lengths.push_back(len);
  }
  const double n = static_cast<double>(result.returns.size());
  result.mean_return = std::accumulate(result.returns.begin(), result.returns.end(), 0.0) / n;
  double var = 0.0;
  for (double x : result.returns)
    var += (x - result.mean_return) * (x - result.mean_return);
  result.std_return = std::sqrt(var / n);
  return result;
}

void Trainer::save(BinaryWriter& out) const
{
  out.writeTag("trainer");
  out.write<uint64_t>(seed_);
  out.write<uint64_t>(eval_seed_);
  out.write<uint64_t>(state_.step);
  out.write<uint64_t>(state_.episode);
  out.write<uint64_t>(state_.evaluations);
  out.write<uint8_t>(state_.need_reset);
  out.write<uint8_t>(state_.seeded);
  out.writeMatrix(state_.obs);
  out.write<double>(state_.episode_return);
  out.write<uint64_t>(state_.episode_length);
  out.writeVector(std::vector<double>(state_.recent_returns.begin(), state_.recent_returns.end()));
  out.writeTag("env");
  env_->saveState(out);
  out.writeTag("agent");
  agent_->save(out, rl::SaveOptions{config_.save_replay});
}

void Trainer::load(BinaryReader& in)
{
  in.expectTag("trainer");
  TrainerState s;
  const auto seed = in.read<uint64_t>();
  const auto eval_seed = in.read<uint64_t>();
  s.step = in.read<uint64_t>();
  s.episode = in.read<uint64_t>();
  s.evaluations = in.read<uint64_t>();
  s.need_reset = in.read<uint8_t>() != 0;
  s.seeded = in.read<uint8_t>() != 0;
  in.readMatrix(s.obs, true);
  s.episode_return = in.read<double>();
  s.episode_length = in.read<uint64_t>();
  const auto recent = in.readVector<double>();
  s.recent_returns.assign(recent.begin(), recent.end());
  if (!s.need_reset && s.obs.size() != env_->observationSpace().dim())
    in.fail("observation has " + std::to_string(s.obs.size()) + " entries, the env has " +
            std::to_string(env_->observationSpace().dim()));
  in.expectTag("env");
  env_->loadState(in);
  in.expectTag("agent");
  agent_->load(in);
  seed_ = seed;
  eval_seed_ = eval_seed;
  state_ = std::move(s);
}

}  // namespace snake_rl::train
