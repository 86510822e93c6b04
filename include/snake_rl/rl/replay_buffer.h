// Uniform experience replay for the off-policy agents (DQN, DDPG): a ring buffer preallocated at construction,
// float storage (the networks are float), one transition per column, `terminated` and `truncated` kept apart so
// the agent bootstraps on truncation and not on termination. The prioritized buffer derives from this one.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace rl
{
/// A sampled minibatch, one transition per column. `sample(batch_size, out)` reuses the storage of `out`, so an
/// agent that keeps one Batch allocates nothing on the hot path.
struct Batch
{
  Eigen::MatrixXf obs;          // (obs_dim x B)
  Eigen::MatrixXf actions;      // (act_dim x B); a discrete action is its index as a float, act_dim 1
  Eigen::VectorXf rewards;      // (B)
  Eigen::MatrixXf next_obs;     // (obs_dim x B); after a truncation: the final observation of the cut episode
  Eigen::VectorXf terminated;   // (B) 0 or 1: no bootstrap
  Eigen::VectorXf truncated;    // (B) 0 or 1: the episode was cut; next_obs still has a value
  Eigen::VectorXf weights;      // (B) importance weights; all 1 from the uniform buffer
  std::vector<size_t> indices;  // (B) storage slots, for PrioritizedReplayBuffer::updatePriorities

  size_t size() const { return indices.size(); }
};

class ReplayBuffer
{
public:
  /// Allocates all storage now, so a buffer too large for memory fails at start-up, not after hours of training.
  /// Throws InvalidArgument for a zero capacity or non-positive dims.
  ReplayBuffer(size_t capacity, int obs_dim, int act_dim, uint64_t seed);
  virtual ~ReplayBuffer() = default;

  ReplayBuffer(const ReplayBuffer&) = default;
  ReplayBuffer& operator=(const ReplayBuffer&) = default;
  ReplayBuffer(ReplayBuffer&&) = default;
  ReplayBuffer& operator=(ReplayBuffer&&) = default;

  /// Stores one transition, overwriting the oldest once full, and returns the slot it went to. Throws ShapeError
  /// for wrong sizes and InvalidArgument for NaN/Inf (a poisoned transition would be replayed for a long time).
  virtual size_t add(const Eigen::Ref<const Eigen::VectorXf>& obs,       // (obs_dim)
                     const Eigen::Ref<const Eigen::VectorXf>& action,    // (act_dim)
                     float reward,                                       //
                     const Eigen::Ref<const Eigen::VectorXf>& next_obs,  // (obs_dim)
                     bool terminated, bool truncated);

  /// Draws `batch_size` transitions uniformly with replacement. Throws InvalidArgument when empty or batch_size 0.
  Batch sample(size_t batch_size);
  /// Same, into `out` (resized only if its shape differs).
  virtual void sample(size_t batch_size, Batch& out);

  size_t size() const { return size_; }
  size_t capacity() const { return capacity_; }
  bool full() const { return size_ == capacity_; }
  int obsDim() const { return obs_dim_; }
  int actDim() const { return act_dim_; }
  /// Slot the next add() writes to.
  size_t position() const { return pos_; }

  /// Reseeds the sampling engine.
  void seed(uint64_t seed) { rng_.seed(seed); }

  /// Read access to one stored transition (slot < size()).
  Eigen::Ref<const Eigen::VectorXf> obsAt(size_t slot) const;
  Eigen::Ref<const Eigen::VectorXf> actionAt(size_t slot) const;
  Eigen::Ref<const Eigen::VectorXf> nextObsAt(size_t slot) const;
  float rewardAt(size_t slot) const;
  bool terminatedAt(size_t slot) const;
  bool truncatedAt(size_t slot) const;

  /// Empties the buffer (storage is kept); the RNG continues.
  virtual void clear();

  /// Writes dims, position, RNG and, if `include_content`, the stored transitions. A checkpoint without the content
  /// is small, but a resumed run then starts from an empty buffer and does not continue bit-exactly.
  virtual void save(BinaryWriter& out, bool include_content = true) const;
  /// Restores what save() wrote; without content the buffer ends empty. Throws SerializationError naming what
  /// mismatched (capacity, dims, positions, truncation) and leaves this object untouched.
  virtual void load(BinaryReader& in);

protected:
  /// Everything load() reads, held apart until all of it has been read and checked.
  struct LoadedState
  {
    size_t pos = 0;
    size_t size = 0;
    bool has_content = false;
    Rng rng;
    Eigen::MatrixXf obs, actions, next_obs;          // (dim x size)
    Eigen::VectorXf rewards, terminated, truncated;  // (size)
  };
  LoadedState readState(BinaryReader& in) const;
  void commitState(LoadedState&& state);
  void fillSlot(size_t slot, size_t b, Batch& out) const;
  void shapeBatch(size_t batch_size, Batch& out) const;
  void checkSlot(size_t slot, const char* who) const;

  size_t capacity_;
  int obs_dim_;
  int act_dim_;
  size_t pos_ = 0;
  size_t size_ = 0;
  Rng rng_;

  Eigen::MatrixXf obs_;         // (obs_dim x capacity)
  Eigen::MatrixXf actions_;     // (act_dim x capacity)
  Eigen::VectorXf rewards_;     // (capacity)
  Eigen::MatrixXf next_obs_;    // (obs_dim x capacity)
  Eigen::VectorXf terminated_;  // (capacity) 0/1, float so a batch copies it without conversion
  Eigen::VectorXf truncated_;   // (capacity) 0/1
};

}  // namespace rl
}  // namespace snake_rl
