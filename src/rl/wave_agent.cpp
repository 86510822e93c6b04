// The open-loop travelling-wave baseline and its cross-entropy search.
#include "snake_rl/rl/wave_agent.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "snake_rl/common/serialization.h"
#include "snake_rl/rl/cross_entropy.h"

namespace snake_rl::rl
{
void WaveConfig::validate() const
{
  if (!(control_period > 0))
    throw ConfigError("agent.control_period: must be positive");
  if (population < 2)
    throw ConfigError("agent.population: must be at least 2");
  if (elites < 1 || elites > population)
    throw ConfigError("agent.elites: must be in [1, population]");
  if (!(amplitude_low <= amplitude_high) || !(frequency_low <= frequency_high) || !(phase_low <= phase_high))
    throw ConfigError("agent: each search box needs low <= high (amplitude, frequency, phase)");
  if (!(min_spread > 0))
    throw ConfigError("agent.min_spread: must be positive");
}

WaveAgent::WaveAgent(const WaveConfig& config, const env::Space& action_space, uint64_t seed)
  : PerEnvAgent(action_space.dim()), config_(config), rng_(seed), best_return_(-std::numeric_limits<double>::infinity())
{
  config_.validate();
  if (action_space.isDiscrete())
    throw InvalidArgument("the wave gait needs a box action space (joint efforts)");
  dim_ = action_space.dim();
  low_ = action_space.low;
  high_ = action_space.high;
  box_low_ << config_.amplitude_low, config_.frequency_low, config_.phase_low;
  box_high_ << config_.amplitude_high, config_.frequency_high, config_.phase_high;
  mean_ = 0.5 * (box_low_ + box_high_);
  spread_ = 0.5 * (box_high_ - box_low_);
  best_ = mean_;
  candidate_ = mean_;
}

Eigen::VectorXd WaveAgent::gait(const Eigen::Vector3d& p, uint64_t step) const
{
  const double t = static_cast<double>(step) * config_.control_period;
  Eigen::VectorXd a(dim_);
  for (int i = 0; i < dim_; ++i)
    a[i] = std::clamp(p[0] * std::sin(2.0 * M_PI * p[1] * t - i * p[2]), low_[i], high_[i]);
  return a;
}

void WaveAgent::sampleCandidate()
{
  // The first generation covers the whole box uniformly: a Gaussian around the box centre lets the
  // search collapse onto a flat region (tiny amplitude, wrong frequency) before it has seen a good gait.
  for (int k = 0; k < 3; ++k)
    candidate_[k] = generations_ == 0 ? uniform(rng_, box_low_[k], box_high_[k])
                                      : std::clamp(normal(rng_, mean_[k], spread_[k]), box_low_[k], box_high_[k]);
}

void WaveAgent::episodeStart(int /*env*/)
{
  sampleCandidate();
  episode_step_ = 0;
  episode_return_ = 0.0;
  in_episode_ = true;
}

void WaveAgent::actOne(const Column& /*obs*/, bool explore, bool training, ColumnOut action)
{
  if (training)
    action = gait(candidate_, episode_step_);
  else
    action = gait(explore ? candidate_ : best_, eval_step_++);
}

void WaveAgent::observeOne(const Column& /*obs*/, const Column& /*action*/, double reward, const Column& /*next_obs*/,
                           bool terminated, bool truncated)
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

void WaveAgent::endGeneration()
{
  crossEntropyUpdate(generation_, generation_returns_, config_.elites,
                     Eigen::Vector3d(config_.min_spread * (box_high_ - box_low_)), &mean_, &spread_);
  generation_.clear();
  generation_returns_.clear();
  ++generations_;
}

Metrics WaveAgent::metrics() const
{
  return {{"charts/best_return", best_return_},
          {"charts/amplitude", best_[0]},
          {"charts/frequency", best_[1]},
          {"charts/phase_lag", best_[2]},
          {"charts/generations", static_cast<double>(generations_)}};
}

void WaveAgent::save(BinaryWriter& out, const SaveOptions& /*options*/) const
{
  out.writeTag("wave");
  out.write<int32_t>(dim_);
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

void WaveAgent::load(BinaryReader& in)
{
  in.expectTag("wave");
  if (in.read<int32_t>() != dim_)
    in.fail("wave gait for another number of joints");
  Rng rng;
  in.readRng(rng);
  Eigen::Vector3d mean, spread, candidate, best;
  in.readMatrix(mean);
  in.readMatrix(spread);
  in.readMatrix(candidate);
  in.readMatrix(best);
  const double best_return = in.read<double>();
  const auto n = in.read<uint64_t>();
  if (n > static_cast<uint64_t>(config_.population))
    in.fail("generation of " + std::to_string(n) + " candidates, population is " + std::to_string(config_.population));
  std::vector<Eigen::Vector3d> generation(n);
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
