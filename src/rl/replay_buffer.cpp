// Uniform replay: storage, sampling and (de)serialization.
#include "snake_rl/rl/replay_buffer.h"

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
constexpr char kTag[] = "snake_rl::rl::ReplayBuffer";
constexpr uint32_t kVersion = 1;
}  // namespace

ReplayBuffer::ReplayBuffer(size_t capacity, int obs_dim, int act_dim, uint64_t seed)
  : capacity_(capacity), obs_dim_(obs_dim), act_dim_(act_dim), rng_(seed)
{
  if (capacity == 0)
    throw InvalidArgument("ReplayBuffer: capacity must be positive");
  if (obs_dim <= 0 || act_dim <= 0)
    throw InvalidArgument("ReplayBuffer: obs_dim " + std::to_string(obs_dim) + " and act_dim " +
                          std::to_string(act_dim) + " must be positive");
  const auto n = static_cast<Eigen::Index>(capacity);
  obs_.setZero(obs_dim, n);
  actions_.setZero(act_dim, n);
  rewards_.setZero(n);
  next_obs_.setZero(obs_dim, n);
  terminated_.setZero(n);
  truncated_.setZero(n);
}

size_t ReplayBuffer::add(const Eigen::Ref<const Eigen::VectorXf>& obs, const Eigen::Ref<const Eigen::VectorXf>& action,
                         float reward, const Eigen::Ref<const Eigen::VectorXf>& next_obs, bool terminated,
                         bool truncated)
{
  // Check everything before writing, so a rejected transition leaves the buffer as it was.
  detail::checkVector(obs, obs_dim_, "ReplayBuffer::add", "obs");
  detail::checkVector(action, act_dim_, "ReplayBuffer::add", "action");
  detail::checkVector(next_obs, obs_dim_, "ReplayBuffer::add", "next_obs");
  detail::checkFinite(reward, "ReplayBuffer::add", "reward");

  const size_t slot = pos_;
  const auto c = static_cast<Eigen::Index>(slot);
  obs_.col(c) = obs;
  actions_.col(c) = action;
  rewards_(c) = reward;
  next_obs_.col(c) = next_obs;
  terminated_(c) = terminated ? 1.0f : 0.0f;
  truncated_(c) = truncated ? 1.0f : 0.0f;
  pos_ = (pos_ + 1) % capacity_;
  if (size_ < capacity_)
    ++size_;
  return slot;
}

Batch ReplayBuffer::sample(size_t batch_size)
{
  Batch out;
  sample(batch_size, out);
  return out;
}

void ReplayBuffer::shapeBatch(size_t batch_size, Batch& out) const
{
  if (batch_size == 0)
    throw InvalidArgument("ReplayBuffer::sample: batch_size must be positive");
  if (size_ == 0)
    throw InvalidArgument("ReplayBuffer::sample: the buffer is empty");
  // Eigen's resize keeps the allocation when the element count is unchanged: no allocation in steady state.
  const auto b = static_cast<Eigen::Index>(batch_size);
  out.obs.resize(obs_dim_, b);
  out.actions.resize(act_dim_, b);
  out.rewards.resize(b);
  out.next_obs.resize(obs_dim_, b);
  out.terminated.resize(b);
  out.truncated.resize(b);
  out.weights.resize(b);
  out.indices.resize(batch_size);
}

void ReplayBuffer::fillSlot(size_t slot, size_t b, Batch& out) const
{
  const auto c = static_cast<Eigen::Index>(slot);
  const auto j = static_cast<Eigen::Index>(b);
  out.obs.col(j) = obs_.col(c);
  out.actions.col(j) = actions_.col(c);
  out.rewards(j) = rewards_(c);
  out.next_obs.col(j) = next_obs_.col(c);
  out.terminated(j) = terminated_(c);
  out.truncated(j) = truncated_(c);
  out.indices[b] = slot;
}

void ReplayBuffer::sample(size_t batch_size, Batch& out)
{
  shapeBatch(batch_size, out);
  for (size_t b = 0; b < batch_size; ++b)
    fillSlot(static_cast<size_t>(uniformIndex(rng_, size_)), b, out);
  out.weights.setOnes();
}

void ReplayBuffer::checkSlot(size_t slot, const char* who) const
{
  if (slot >= size_)
    throw InvalidArgument(std::string("ReplayBuffer::") + who + ": slot " + std::to_string(slot) +
                          " out of range, size " + std::to_string(size_));
}

Eigen::Ref<const Eigen::VectorXf> ReplayBuffer::obsAt(size_t slot) const
{
  checkSlot(slot, "obsAt");
  return obs_.col(static_cast<Eigen::Index>(slot));
}

Eigen::Ref<const Eigen::VectorXf> ReplayBuffer::actionAt(size_t slot) const
{
  checkSlot(slot, "actionAt");
  return actions_.col(static_cast<Eigen::Index>(slot));
}

Eigen::Ref<const Eigen::VectorXf> ReplayBuffer::nextObsAt(size_t slot) const
{
  checkSlot(slot, "nextObsAt");
  return next_obs_.col(static_cast<Eigen::Index>(slot));
}

float ReplayBuffer::rewardAt(size_t slot) const
{
  checkSlot(slot, "rewardAt");
  return rewards_(static_cast<Eigen::Index>(slot));
}

bool ReplayBuffer::terminatedAt(size_t slot) const
{
  checkSlot(slot, "terminatedAt");
  return terminated_(static_cast<Eigen::Index>(slot)) != 0.0f;
}

bool ReplayBuffer::truncatedAt(size_t slot) const
{
  checkSlot(slot, "truncatedAt");
  return truncated_(static_cast<Eigen::Index>(slot)) != 0.0f;
}

void ReplayBuffer::clear()
{
  pos_ = 0;
  size_ = 0;
}

void ReplayBuffer::save(BinaryWriter& out, bool include_content) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  out.write<uint64_t>(capacity_);
  out.write<int32_t>(obs_dim_);
  out.write<int32_t>(act_dim_);
  out.write<uint64_t>(include_content ? pos_ : 0);
  out.write<uint64_t>(include_content ? size_ : 0);
  out.write<uint8_t>(include_content ? 1 : 0);
  out.writeRng(rng_);
  if (!include_content)
    return;
  // Only the filled slots: a young buffer with a large capacity stays small on disk.
  const auto n = static_cast<Eigen::Index>(size_);
  out.writeTag("content");
  out.writeMatrix(obs_.leftCols(n));
  out.writeMatrix(actions_.leftCols(n));
  out.writeMatrix(rewards_.head(n));
  out.writeMatrix(next_obs_.leftCols(n));
  out.writeMatrix(terminated_.head(n));
  out.writeMatrix(truncated_.head(n));
}

ReplayBuffer::LoadedState ReplayBuffer::readState(BinaryReader& in) const
{
  in.expectTag(kTag);
  detail::readVersion(in, "ReplayBuffer", kVersion);
  detail::readExpected<uint64_t>(in, "ReplayBuffer capacity", capacity_);
  detail::readExpected<int32_t>(in, "ReplayBuffer obs_dim", obs_dim_);
  detail::readExpected<int32_t>(in, "ReplayBuffer act_dim", act_dim_);
  LoadedState s;
  s.pos = in.read<uint64_t>();
  s.size = in.read<uint64_t>();
  s.has_content = in.read<uint8_t>() != 0;
  // A ring buffer fills slots 0..size-1 before it wraps, so pos == size until full.
  if (s.size > capacity_ || s.pos >= capacity_ || (s.size < capacity_ && s.pos != s.size))
    in.fail("ReplayBuffer position " + std::to_string(s.pos) + " and size " + std::to_string(s.size) +
            " are inconsistent with capacity " + std::to_string(capacity_));
  if (!s.has_content && s.size != 0)
    in.fail("ReplayBuffer without content claims size " + std::to_string(s.size));
  in.readRng(s.rng);
  if (!s.has_content)
    return s;
  const auto n = static_cast<Eigen::Index>(s.size);
  in.expectTag("content");
  s.obs = detail::readMatrixAs<Eigen::MatrixXf>(in, "ReplayBuffer obs", obs_dim_, n);
  s.actions = detail::readMatrixAs<Eigen::MatrixXf>(in, "ReplayBuffer actions", act_dim_, n);
  s.rewards = detail::readMatrixAs<Eigen::VectorXf>(in, "ReplayBuffer rewards", n, 1);
  s.next_obs = detail::readMatrixAs<Eigen::MatrixXf>(in, "ReplayBuffer next_obs", obs_dim_, n);
  s.terminated = detail::readMatrixAs<Eigen::VectorXf>(in, "ReplayBuffer terminated", n, 1);
  s.truncated = detail::readMatrixAs<Eigen::VectorXf>(in, "ReplayBuffer truncated", n, 1);
  return s;
}

void ReplayBuffer::commitState(LoadedState&& s)
{
  const auto n = static_cast<Eigen::Index>(s.size);
  pos_ = s.pos;
  size_ = s.size;
  rng_ = s.rng;
  if (n > 0)
  {
    obs_.leftCols(n) = s.obs;
    actions_.leftCols(n) = s.actions;
    rewards_.head(n) = s.rewards;
    next_obs_.leftCols(n) = s.next_obs;
    terminated_.head(n) = s.terminated;
    truncated_.head(n) = s.truncated;
  }
}

void ReplayBuffer::load(BinaryReader& in)
{
  commitState(readState(in));
}

}  // namespace rl
}  // namespace snake_rl
