// The steered travelling-wave baseline of the command tasks and its cross-entropy search.
#include "snake_rl/rl/steer_wave_agent.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/cross_entropy.h"

namespace snake_rl::rl
{
void SteerWaveConfig::validate() const
{
  if (!(control_period > 0))
    throw ConfigError("agent.control_period: must be positive");
  if (population < 2)
    throw ConfigError("agent.population: must be at least 2");
  if (elites < 1 || elites > population)
    throw ConfigError("agent.elites: must be in [1, population]");
  if (!(amplitude_low <= amplitude_high) || !(amplitude_gain_low <= amplitude_gain_high) ||
      !(frequency_low <= frequency_high) || !(phase_low <= phase_high) || !(steer_gain_low <= steer_gain_high))
    throw ConfigError(
        "agent: each search box needs low <= high (amplitude, amplitude_gain, frequency, phase, "
        "steer_gain)");
  if (!(min_spread > 0))
    throw ConfigError("agent.min_spread: must be positive");
}

SteerWaveAgent::SteerWaveAgent(const SteerWaveConfig& config, const std::string& task,
                               const env::Space& observation_space, const env::Space& action_space, uint64_t seed)
  : PerEnvAgent(action_space.dim()), config_(config), rng_(seed), best_return_(-std::numeric_limits<double>::infinity())
{
  config_.validate();
  if (action_space.isDiscrete())
    throw InvalidArgument("the steered wave needs a box action space (joint efforts)");
  if (task != "velocity" && task != "goal")
    throw InvalidArgument("the steered wave follows the velocity or the goal task's command, not the " + task +
                          " task (env_options.task); the forward task's baseline is `wave`");
  goal_ = task == "goal";
  dim_ = action_space.dim();
  command_index_ = 2 * dim_ + 3;
  const int expected = 2 * dim_ + (goal_ ? 6 : 7);
  // The goal task may add its clock's two entries (goal_phase_hz); the wave keeps its own clock and ignores them.
  const bool goal_clock = goal_ && observation_space.dim() == expected + 2;
  if (observation_space.dim() != expected && !goal_clock)
    throw InvalidArgument(
        "the steered wave expects the " + task + " task's observation of " + std::to_string(expected) +
        (goal_ ? " (or, with goal_phase_hz, " + std::to_string(expected + 2) + ")" : "") + " values for " +
        std::to_string(dim_) + " joints, got " + std::to_string(observation_space.dim()));
  obs_dim_ = observation_space.dim();
  low_ = action_space.low;
  high_ = action_space.high;
  box_low_ << config_.amplitude_low, config_.amplitude_gain_low, config_.frequency_low, config_.phase_low,
      config_.steer_gain_low;
  box_high_ << config_.amplitude_high, config_.amplitude_gain_high, config_.frequency_high, config_.phase_high,
      config_.steer_gain_high;
  mean_ = 0.5 * (box_low_ + box_high_);
  spread_ = 0.5 * (box_high_ - box_low_);
  best_ = mean_;
  candidate_ = mean_;
}

Eigen::VectorXd SteerWaveAgent::gait(const Params& p, const Eigen::Ref<const Eigen::VectorXd>& obs, uint64_t step) const
{
  double speed = 0.0;
  double steer = 0.0;
  if (goal_)
    steer = std::atan2(obs[command_index_ + 1], obs[command_index_]);  // the target's bearing, rad
  else
  {
    speed = obs[command_index_];
    steer = obs[command_index_ + 1];  // the commanded yaw rate
  }
  const double amplitude = p[0] + p[1] * speed;
  const double bias = std::clamp(p[4] * steer, -1.0, 1.0);
  const double t = static_cast<double>(step) * config_.control_period;
  Eigen::VectorXd a(dim_);
  for (int i = 0; i < dim_; ++i)
    a[i] = std::clamp(bias + amplitude * std::sin(2.0 * M_PI * p[2] * t - i * p[3]), low_[i], high_[i]);
  return a;
}

void SteerWaveAgent::sampleCandidate()
{
  for (int k = 0; k < kParams; ++k)
    candidate_[k] = generations_ == 0 ? uniform(rng_, box_low_[k], box_high_[k])
                                      : std::clamp(normal(rng_, mean_[k], spread_[k]), box_low_[k], box_high_[k]);
}

void SteerWaveAgent::episodeStart(int /*env*/)
{
  sampleCandidate();
  episode_step_ = 0;
  episode_return_ = 0.0;
  in_episode_ = true;
}

void SteerWaveAgent::actOne(const Column& obs, bool explore, bool training, ColumnOut action)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("steer_wave: observation of " + std::to_string(obs.size()) + " values, expected " +
                     std::to_string(obs_dim_));
  if (training)
    action = gait(candidate_, obs, episode_step_);
  else
    action = gait(explore ? candidate_ : best_, obs, eval_step_++);
}

void SteerWaveAgent::observeOne(const Column& /*obs*/, const Column& /*action*/, double reward,
                                const Column& /*next_obs*/, bool terminated, bool truncated)
{
  ++steps_;
  ++episode_step_;
  episode_return_ += reward;
  if (!(terminated || truncated) || !in_episode_)
    return;
  in_episode_ = false;
  generation_.push_back(candidate_);
  generation_returns_.push_back(episode_return_);
  if (episode_return_ > best_return_)
  {
    best_return_ = episode_return_;
    best_ = candidate_;
  }
  if (static_cast<int>(generation_.size()) >= config_.population)
    endGeneration();
}

void SteerWaveAgent::endGeneration()
{
  crossEntropyUpdate(generation_, generation_returns_, config_.elites,
                     Params(config_.min_spread * (box_high_ - box_low_)), &mean_, &spread_);
  generation_.clear();
  generation_returns_.clear();
  ++generations_;
}

Metrics SteerWaveAgent::metrics() const
{
  return {{"charts/best_return", best_return_},
          {"charts/amplitude", best_[0]},
          {"charts/amplitude_gain", best_[1]},
          {"charts/frequency", best_[2]},
          {"charts/phase_lag", best_[3]},
          {"charts/steer_gain", best_[4]},
          {"charts/generations", static_cast<double>(generations_)}};
}

void SteerWaveAgent::save(BinaryWriter& out, const SaveOptions& /*options*/) const
{
  out.writeTag("steer_wave");
  out.write<int32_t>(dim_);
  out.write<uint8_t>(goal_ ? 1 : 0);
  out.writeRng(rng_);
  out.writeMatrix(mean_);
  out.writeMatrix(spread_);
  out.writeMatrix(candidate_);
  out.writeMatrix(best_);
  out.write<double>(best_return_);
  out.write<uint64_t>(generation_.size());
  for (size_t k = 0; k < generation_.size(); ++k)
  {
    out.writeMatrix(generation_[k]);
    out.write<double>(generation_returns_[k]);
  }
  out.write<double>(episode_return_);
  out.write<uint8_t>(in_episode_);
  out.write<uint64_t>(episode_step_);
  out.write<uint64_t>(eval_step_);
  out.write<uint64_t>(steps_);
  out.write<uint64_t>(generations_);
}

void SteerWaveAgent::load(BinaryReader& in)
{
  in.expectTag("steer_wave");
  if (in.read<int32_t>() != dim_)
    in.fail("steered wave for another number of joints");
  if ((in.read<uint8_t>() != 0) != goal_)
    in.fail("steered wave of the other task");
  Rng rng;
  in.readRng(rng);
  Params mean, spread, candidate, best;
  in.readMatrix(mean);
  in.readMatrix(spread);
  in.readMatrix(candidate);
  in.readMatrix(best);
  const double best_return = in.read<double>();
  const auto n = in.read<uint64_t>();
  if (n > static_cast<uint64_t>(config_.population))
    in.fail("generation of " + std::to_string(n) + " candidates, population is " + std::to_string(config_.population));
  std::vector<Params> generation(n);
  std::vector<double> returns(n);
  for (uint64_t k = 0; k < n; ++k)
  {
    in.readMatrix(generation[k]);
    returns[k] = in.read<double>();
  }
  const double episode_return = in.read<double>();
  const bool in_episode = in.read<uint8_t>() != 0;
  const auto episode_step = in.read<uint64_t>();
  const auto eval_step = in.read<uint64_t>();
  const auto steps = in.read<uint64_t>();
  const auto generations = in.read<uint64_t>();
  rng_ = rng;
  mean_ = mean;
  spread_ = spread;
  candidate_ = candidate;
  best_ = best;
  best_return_ = best_return;
  generation_ = std::move(generation);
  generation_returns_ = std::move(returns);
  episode_return_ = episode_return;
  in_episode_ = in_episode;
  episode_step_ = episode_step;
  eval_step_ = eval_step;
  steps_ = steps;
  generations_ = generations;
}

}  // namespace snake_rl::rl
