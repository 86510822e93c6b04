// Proportional prioritized replay on top of the uniform ring buffer.
#include "snake_rl/rl/prioritized_replay_buffer.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace rl
{
namespace
{
constexpr char kTag[] = "snake_rl::rl::PrioritizedReplayBuffer";
constexpr uint32_t kVersion = 1;

const PrioritizedReplayConfig& checked(const PrioritizedReplayConfig& c)
{
  if (!(c.alpha >= 0.0) || !std::isfinite(c.alpha))
    throw InvalidArgument("PrioritizedReplayBuffer: alpha " + std::to_string(c.alpha) + " must be >= 0");
  if (!(c.beta0 >= 0.0 && c.beta0 <= 1.0))
    throw InvalidArgument("PrioritizedReplayBuffer: beta0 " + std::to_string(c.beta0) + " must lie in [0, 1]");
  if (!(c.epsilon > 0.0) || !std::isfinite(c.epsilon))
    throw InvalidArgument("PrioritizedReplayBuffer: epsilon " + std::to_string(c.epsilon) + " must be > 0");
  if (c.beta_steps == 0)
    throw InvalidArgument("PrioritizedReplayBuffer: beta_steps must be positive");
  return c;
}
}  // namespace

PrioritizedReplayBuffer::PrioritizedReplayBuffer(size_t capacity, int obs_dim, int act_dim, uint64_t seed,
                                                 const PrioritizedReplayConfig& config)
  : ReplayBuffer(capacity, obs_dim, act_dim, seed),
    config_(checked(config)),
    beta_(config.beta0),
    sum_tree_(capacity),
    min_tree_(capacity)
{
}

size_t PrioritizedReplayBuffer::add(const Eigen::Ref<const Eigen::VectorXf>& obs,
                                    const Eigen::Ref<const Eigen::VectorXf>& action, float reward,
                                    const Eigen::Ref<const Eigen::VectorXf>& next_obs, bool terminated, bool truncated)
{
  const size_t slot = ReplayBuffer::add(obs, action, reward, next_obs, terminated, truncated);
  sum_tree_.update(slot, max_priority_);
  min_tree_.update(slot, max_priority_);
  return slot;
}

void PrioritizedReplayBuffer::sample(size_t batch_size, Batch& out)
{
  shapeBatch(batch_size, out);
  const double total = sum_tree_.total();
  const double segment = total / static_cast<double>(batch_size);
  const double n = static_cast<double>(size_);
  // The largest weight belongs to the smallest priority; dividing by it keeps every weight in (0, 1].
  const double p_min = min_tree_.min() / total;
  const double max_weight = std::pow(p_min * n, -beta_);
  for (size_t b = 0; b < batch_size; ++b)
  {
    // One draw per stratum; min() guards the last stratum's upper edge against rounding past total.
    const double mass = std::min((static_cast<double>(b) + uniform01(rng_)) * segment, total);
    const size_t slot = sum_tree_.find(mass);
    fillSlot(slot, b, out);
    const double p_sample = sum_tree_.get(slot) / total;
    out.weights(static_cast<Eigen::Index>(b)) = static_cast<float>(std::pow(p_sample * n, -beta_) / max_weight);
  }
}

void PrioritizedReplayBuffer::updatePriorities(const std::vector<size_t>& indices,
                                               const Eigen::Ref<const Eigen::VectorXf>& td_errors)
{
  if (static_cast<Eigen::Index>(indices.size()) != td_errors.size())
    throw ShapeError("PrioritizedReplayBuffer::updatePriorities: " + std::to_string(indices.size()) + " indices but " +
                     std::to_string(td_errors.size()) + " td errors");
  // Validate all before changing any, so a bad batch leaves the priorities as they were.
  for (size_t k = 0; k < indices.size(); ++k)
  {
    if (indices[k] >= size_)
      throw InvalidArgument("PrioritizedReplayBuffer::updatePriorities: index " + std::to_string(indices[k]) +
                            " (entry " + std::to_string(k) + ") out of range, size " + std::to_string(size_));
    if (!std::isfinite(td_errors(static_cast<Eigen::Index>(k))))
      throw InvalidArgument("PrioritizedReplayBuffer::updatePriorities: td error " + std::to_string(k) +
                            " is not finite");
  }
  for (size_t k = 0; k < indices.size(); ++k)
  {
    const double td = std::abs(static_cast<double>(td_errors(static_cast<Eigen::Index>(k))));
    const double p = std::pow(td + config_.epsilon, config_.alpha);
    sum_tree_.update(indices[k], p);
    min_tree_.update(indices[k], p);
    max_priority_ = std::max(max_priority_, p);
  }
}

double PrioritizedReplayBuffer::betaAt(uint64_t step) const
{
  const double fraction = std::min(static_cast<double>(step) / static_cast<double>(config_.beta_steps), 1.0);
  return config_.beta0 + fraction * (1.0 - config_.beta0);
}

void PrioritizedReplayBuffer::setBeta(double beta)
{
  if (!(beta >= 0.0 && beta <= 1.0))
    throw InvalidArgument("PrioritizedReplayBuffer::setBeta: beta " + std::to_string(beta) + " must lie in [0, 1]");
  beta_ = beta;
}

double PrioritizedReplayBuffer::priorityAt(size_t slot) const
{
  checkSlot(slot, "priorityAt");
  return sum_tree_.get(slot);
}

void PrioritizedReplayBuffer::clear()
{
  ReplayBuffer::clear();
  sum_tree_.clear();
  min_tree_.clear();
}

void PrioritizedReplayBuffer::save(BinaryWriter& out, bool include_content) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  ReplayBuffer::save(out, include_content);
  out.writeTag("priorities");
  out.write<double>(config_.alpha);
  out.write<double>(config_.epsilon);
  out.write<double>(beta_);
  out.write<double>(max_priority_);
  std::vector<double> leaves;
  if (include_content)
  {
    leaves = sum_tree_.leaves();
    leaves.resize(size_);
  }
  out.writeVector(leaves);
}

void PrioritizedReplayBuffer::load(BinaryReader& in)
{
  in.expectTag(kTag);
  detail::readVersion(in, "PrioritizedReplayBuffer", kVersion);
  LoadedState base = readState(in);
  in.expectTag("priorities");
  detail::readExpected<double>(in, "PrioritizedReplayBuffer alpha", config_.alpha);
  detail::readExpected<double>(in, "PrioritizedReplayBuffer epsilon", config_.epsilon);
  const auto beta = in.read<double>();
  const auto max_priority = in.read<double>();
  auto leaves = in.readVector<double>();
  if (!(beta >= 0.0 && beta <= 1.0))
    in.fail("PrioritizedReplayBuffer beta " + std::to_string(beta) + " outside [0, 1]");
  if (!(max_priority > 0.0) || !std::isfinite(max_priority))
    in.fail("PrioritizedReplayBuffer max priority " + std::to_string(max_priority) + " is not positive");
  if (leaves.size() != base.size)
    in.fail("PrioritizedReplayBuffer has " + std::to_string(leaves.size()) + " priorities for " +
            std::to_string(base.size) + " transitions");
  for (size_t i = 0; i < leaves.size(); ++i)
    if (!(leaves[i] > 0.0) || !std::isfinite(leaves[i]) || leaves[i] > max_priority)
      in.fail("PrioritizedReplayBuffer priority " + std::to_string(i) + " is " + std::to_string(leaves[i]) +
              ", must lie in (0, max priority]");

  // Everything read and checked: commit.
  commitState(std::move(base));
  beta_ = beta;
  max_priority_ = max_priority;
  leaves.resize(capacity_, 0.0);
  sum_tree_.setLeaves(leaves);
  min_tree_.clear();
  for (size_t i = 0; i < size_; ++i)
    min_tree_.update(i, leaves[i]);
}

}  // namespace rl
}  // namespace snake_rl
