// Rollout storage, GAE with exact truncation handling, minibatch sampling and (de)serialization.
#include "snake_rl/rl/rollout_buffer.h"

#include <algorithm>
#include <string>
#include <utility>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace rl
{
namespace
{
constexpr char kTag[] = "snake_rl::rl::RolloutBuffer";
constexpr uint32_t kVersion = 1;

void checkFlags(const Eigen::Ref<const Eigen::VectorXf>& flags, Eigen::Index n, const char* what)
{
  detail::checkVector(flags, n, "RolloutBuffer::add", what);
  for (Eigen::Index i = 0; i < n; ++i)
    if (flags(i) != 0.0f && flags(i) != 1.0f)
      throw InvalidArgument(std::string("RolloutBuffer::add: ") + what + "[" + std::to_string(i) + "] is " +
                            std::to_string(flags(i)) + ", must be 0 or 1");
}
}  // namespace

RolloutBuffer::RolloutBuffer(size_t n_steps, int obs_dim, int act_dim, uint64_t seed, size_t n_envs)
  : n_steps_(n_steps), n_envs_(n_envs), obs_dim_(obs_dim), act_dim_(act_dim), rng_(seed)
{
  if (n_steps == 0 || n_envs == 0)
    throw InvalidArgument("RolloutBuffer: n_steps " + std::to_string(n_steps) + " and n_envs " +
                          std::to_string(n_envs) + " must be positive");
  if (obs_dim <= 0 || act_dim <= 0)
    throw InvalidArgument("RolloutBuffer: obs_dim " + std::to_string(obs_dim) + " and act_dim " +
                          std::to_string(act_dim) + " must be positive");
  const auto n = static_cast<Eigen::Index>(n_steps * n_envs);
  obs_.setZero(obs_dim, n);
  actions_.setZero(act_dim, n);
  rewards_.setZero(n);
  values_.setZero(n);
  log_probs_.setZero(n);
  terminated_.setZero(n);
  truncated_.setZero(n);
  truncation_values_.setZero(n);
  advantages_.setZero(n);
  returns_.setZero(n);
}

void RolloutBuffer::add(const Eigen::Ref<const Eigen::MatrixXf>& obs, const Eigen::Ref<const Eigen::MatrixXf>& actions,
                        const Eigen::Ref<const Eigen::VectorXf>& rewards,
                        const Eigen::Ref<const Eigen::VectorXf>& values,
                        const Eigen::Ref<const Eigen::VectorXf>& log_probs,
                        const Eigen::Ref<const Eigen::VectorXf>& terminated,
                        const Eigen::Ref<const Eigen::VectorXf>& truncated,
                        const Eigen::Ref<const Eigen::VectorXf>& truncation_values)
{
  const auto ne = static_cast<Eigen::Index>(n_envs_);
  if (steps_ == n_steps_)
    throw InvalidArgument("RolloutBuffer::add: the buffer is full (" + std::to_string(n_steps_) +
                          " steps); call reset() after the update");
  if (obs.rows() != obs_dim_ || obs.cols() != ne)
    throw ShapeError("RolloutBuffer::add: obs is " + std::to_string(obs.rows()) + "x" + std::to_string(obs.cols()) +
                     ", expected " + std::to_string(obs_dim_) + "x" + std::to_string(ne));
  if (actions.rows() != act_dim_ || actions.cols() != ne)
    throw ShapeError("RolloutBuffer::add: actions is " + std::to_string(actions.rows()) + "x" +
                     std::to_string(actions.cols()) + ", expected " + std::to_string(act_dim_) + "x" +
                     std::to_string(ne));
  if (!obs.allFinite())
    throw InvalidArgument("RolloutBuffer::add: obs is not finite");
  if (!actions.allFinite())
    throw InvalidArgument("RolloutBuffer::add: actions is not finite");
  detail::checkVector(rewards, ne, "RolloutBuffer::add", "rewards");
  detail::checkVector(values, ne, "RolloutBuffer::add", "values");
  detail::checkVector(log_probs, ne, "RolloutBuffer::add", "log_probs");
  checkFlags(terminated, ne, "terminated");
  checkFlags(truncated, ne, "truncated");
  detail::checkVector(truncation_values, ne, "RolloutBuffer::add", "truncation_values");

  const auto first = static_cast<Eigen::Index>(steps_ * n_envs_);
  obs_.middleCols(first, ne) = obs;
  actions_.middleCols(first, ne) = actions;
  rewards_.segment(first, ne) = rewards;
  values_.segment(first, ne) = values;
  log_probs_.segment(first, ne) = log_probs;
  terminated_.segment(first, ne) = terminated;
  truncated_.segment(first, ne) = truncated;
  truncation_values_.segment(first, ne) = truncation_values;
  ++steps_;
  advantages_ready_ = false;
}

void RolloutBuffer::add(const Eigen::Ref<const Eigen::VectorXf>& obs, const Eigen::Ref<const Eigen::VectorXf>& action,
                        float reward, float value, float log_prob, bool terminated, bool truncated,
                        float truncation_value)
{
  if (n_envs_ != 1)
    throw InvalidArgument("RolloutBuffer::add: the single-env form needs n_envs 1, this buffer has " +
                          std::to_string(n_envs_));
  // 1-element vectors on the stack: no allocation per step.
  using V1 = Eigen::Matrix<float, 1, 1>;
  add(obs, action, V1::Constant(reward), V1::Constant(value), V1::Constant(log_prob),
      V1::Constant(terminated ? 1.0f : 0.0f), V1::Constant(truncated ? 1.0f : 0.0f), V1::Constant(truncation_value));
}

void RolloutBuffer::computeReturnsAndAdvantage(const Eigen::Ref<const Eigen::VectorXf>& last_values, double gamma,
                                               double gae_lambda)
{
  if (steps_ == 0)
    throw InvalidArgument("RolloutBuffer::computeReturnsAndAdvantage: no steps collected");
  detail::checkVector(last_values, static_cast<Eigen::Index>(n_envs_), "RolloutBuffer::computeReturnsAndAdvantage",
                      "last_values");
  detail::checkFinite(gamma, "RolloutBuffer::computeReturnsAndAdvantage", "gamma");
  detail::checkFinite(gae_lambda, "RolloutBuffer::computeReturnsAndAdvantage", "gae_lambda");
  for (size_t e = 0; e < n_envs_; ++e)
  {
    double gae = 0.0;
    for (size_t t = steps_; t-- > 0;)
    {
      const auto i = static_cast<Eigen::Index>(t * n_envs_ + e);
      double next_value;
      double carry;  // 0 across an episode boundary: the next sample belongs to another episode
      if (terminated_(i) != 0.0f)
      {
        next_value = 0.0;
        carry = 0.0;
      }
      else if (truncated_(i) != 0.0f)
      {
        next_value = truncation_values_(i);
        carry = 0.0;
      }
      else
      {
        next_value = t + 1 == steps_ ? last_values(static_cast<Eigen::Index>(e))
                                     : values_(static_cast<Eigen::Index>((t + 1) * n_envs_ + e));
        carry = 1.0;
      }
      const double delta = rewards_(i) + gamma * next_value - values_(i);
      gae = delta + gamma * gae_lambda * carry * gae;
      advantages_(i) = static_cast<float>(gae);
      returns_(i) = static_cast<float>(gae + values_(i));
    }
  }
  advantages_ready_ = true;
}

void RolloutBuffer::computeReturnsAndAdvantage(float last_value, double gamma, double gae_lambda)
{
  if (n_envs_ != 1)
    throw InvalidArgument(
        "RolloutBuffer::computeReturnsAndAdvantage: the single-env form needs n_envs 1, this "
        "buffer has " +
        std::to_string(n_envs_));
  computeReturnsAndAdvantage(Eigen::Matrix<float, 1, 1>::Constant(last_value), gamma, gae_lambda);
}

void RolloutBuffer::permutation(std::vector<size_t>& out)
{
  const size_t n = size();
  out.resize(n);
  for (size_t i = 0; i < n; ++i)
    out[i] = i;
  // Fisher-Yates from the top, with the unbiased bounded draw of random.h.
  for (size_t i = n; i > 1; --i)
    std::swap(out[i - 1], out[static_cast<size_t>(uniformIndex(rng_, i))]);
}

std::vector<std::vector<size_t>> RolloutBuffer::minibatchIndices(size_t minibatch_size)
{
  if (minibatch_size == 0)
    throw InvalidArgument("RolloutBuffer::minibatchIndices: minibatch_size must be positive");
  std::vector<size_t> perm;
  permutation(perm);
  std::vector<std::vector<size_t>> batches;
  for (size_t start = 0; start < perm.size(); start += minibatch_size)
  {
    const size_t end = std::min(start + minibatch_size, perm.size());
    batches.emplace_back(perm.begin() + static_cast<std::ptrdiff_t>(start),
                         perm.begin() + static_cast<std::ptrdiff_t>(end));
  }
  return batches;
}

void RolloutBuffer::getBatch(const std::vector<size_t>& indices, RolloutBatch& out) const
{
  if (!advantages_ready_)
    throw InvalidArgument("RolloutBuffer::getBatch: call computeReturnsAndAdvantage first");
  const size_t n = size();
  for (size_t k = 0; k < indices.size(); ++k)
    if (indices[k] >= n)
      throw InvalidArgument("RolloutBuffer::getBatch: index " + std::to_string(indices[k]) + " (entry " +
                            std::to_string(k) + ") out of range, size " + std::to_string(n));
  const auto m = static_cast<Eigen::Index>(indices.size());
  out.obs.resize(obs_dim_, m);
  out.actions.resize(act_dim_, m);
  out.old_values.resize(m);
  out.old_log_probs.resize(m);
  out.advantages.resize(m);
  out.returns.resize(m);
  out.indices = indices;
  for (Eigen::Index j = 0; j < m; ++j)
  {
    const auto i = static_cast<Eigen::Index>(indices[static_cast<size_t>(j)]);
    out.obs.col(j) = obs_.col(i);
    out.actions.col(j) = actions_.col(i);
    out.old_values(j) = values_(i);
    out.old_log_probs(j) = log_probs_(i);
    out.advantages(j) = advantages_(i);
    out.returns(j) = returns_(i);
  }
}

void RolloutBuffer::reset()
{
  steps_ = 0;
  advantages_ready_ = false;
}

Eigen::Ref<const Eigen::MatrixXf> RolloutBuffer::observations() const
{
  return obs_.leftCols(static_cast<Eigen::Index>(size()));
}
Eigen::Ref<const Eigen::MatrixXf> RolloutBuffer::actions() const
{
  return actions_.leftCols(static_cast<Eigen::Index>(size()));
}
Eigen::Ref<const Eigen::VectorXf> RolloutBuffer::rewards() const
{
  return rewards_.head(static_cast<Eigen::Index>(size()));
}
Eigen::Ref<const Eigen::VectorXf> RolloutBuffer::values() const
{
  return values_.head(static_cast<Eigen::Index>(size()));
}
Eigen::Ref<const Eigen::VectorXf> RolloutBuffer::logProbs() const
{
  return log_probs_.head(static_cast<Eigen::Index>(size()));
}
Eigen::Ref<const Eigen::VectorXf> RolloutBuffer::advantages() const
{
  return advantages_.head(static_cast<Eigen::Index>(size()));
}
Eigen::Ref<const Eigen::VectorXf> RolloutBuffer::returns() const
{
  return returns_.head(static_cast<Eigen::Index>(size()));
}

void RolloutBuffer::save(BinaryWriter& out) const
{
  const auto n = static_cast<Eigen::Index>(size());
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  out.write<uint64_t>(n_steps_);
  out.write<uint64_t>(n_envs_);
  out.write<int32_t>(obs_dim_);
  out.write<int32_t>(act_dim_);
  out.write<uint64_t>(steps_);
  out.write<uint8_t>(advantages_ready_ ? 1 : 0);
  out.writeRng(rng_);
  out.writeMatrix(obs_.leftCols(n));
  out.writeMatrix(actions_.leftCols(n));
  out.writeMatrix(rewards_.head(n));
  out.writeMatrix(values_.head(n));
  out.writeMatrix(log_probs_.head(n));
  out.writeMatrix(terminated_.head(n));
  out.writeMatrix(truncated_.head(n));
  out.writeMatrix(truncation_values_.head(n));
  out.writeMatrix(advantages_.head(n));
  out.writeMatrix(returns_.head(n));
}

void RolloutBuffer::load(BinaryReader& in)
{
  in.expectTag(kTag);
  detail::readVersion(in, "RolloutBuffer", kVersion);
  detail::readExpected<uint64_t>(in, "RolloutBuffer n_steps", n_steps_);
  detail::readExpected<uint64_t>(in, "RolloutBuffer n_envs", n_envs_);
  detail::readExpected<int32_t>(in, "RolloutBuffer obs_dim", obs_dim_);
  detail::readExpected<int32_t>(in, "RolloutBuffer act_dim", act_dim_);
  const auto steps = in.read<uint64_t>();
  if (steps > n_steps_)
    in.fail("RolloutBuffer holds " + std::to_string(steps) + " steps, more than n_steps " + std::to_string(n_steps_));
  const bool ready = in.read<uint8_t>() != 0;
  Rng rng;
  in.readRng(rng);
  const auto n = static_cast<Eigen::Index>(steps * n_envs_);
  using detail::readMatrixAs;
  auto obs = readMatrixAs<Eigen::MatrixXf>(in, "RolloutBuffer obs", obs_dim_, n);
  auto actions = readMatrixAs<Eigen::MatrixXf>(in, "RolloutBuffer actions", act_dim_, n);
  auto rewards = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer rewards", n, 1);
  auto values = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer values", n, 1);
  auto log_probs = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer log_probs", n, 1);
  auto terminated = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer terminated", n, 1);
  auto truncated = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer truncated", n, 1);
  auto truncation_values = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer truncation_values", n, 1);
  auto advantages = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer advantages", n, 1);
  auto returns = readMatrixAs<Eigen::VectorXf>(in, "RolloutBuffer returns", n, 1);

  steps_ = steps;
  advantages_ready_ = ready;
  rng_ = rng;
  obs_.leftCols(n) = obs;
  actions_.leftCols(n) = actions;
  rewards_.head(n) = rewards;
  values_.head(n) = values;
  log_probs_.head(n) = log_probs;
  terminated_.head(n) = terminated;
  truncated_.head(n) = truncated;
  truncation_values_.head(n) = truncation_values;
  advantages_.head(n) = advantages;
  returns_.head(n) = returns;
}

}  // namespace rl
}  // namespace snake_rl
