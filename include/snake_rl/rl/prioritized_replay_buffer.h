// Proportional prioritized experience replay (Schaul et al. 2016, "Prioritized Experience Replay"), following
// OpenAI baselines' PrioritizedReplayBuffer: P(i) = p_i / sum_k p_k with p_i = (|td_i| + epsilon)^alpha,
// stratified sampling, importance weights (N P(i))^-beta normalized by the largest possible weight, beta
// annealed linearly to 1.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "snake_rl/rl/replay_buffer.h"
#include "snake_rl/rl/sum_tree.h"

namespace snake_rl
{
namespace rl
{
/// Defaults are baselines' deepq ones.
struct PrioritizedReplayConfig
{
  double alpha = 0.6;            // how much prioritization: 0 uniform, 1 fully proportional
  double beta0 = 0.4;            // importance-sampling exponent at step 0, annealed linearly to 1
  uint64_t beta_steps = 100000;  // steps over which beta reaches 1 (baselines: the whole run)
  double epsilon = 1e-6;         // added to |td| so no transition gets probability 0
};

class PrioritizedReplayBuffer : public ReplayBuffer
{
public:
  /// Throws InvalidArgument for alpha < 0, beta0 outside [0, 1], epsilon <= 0 or beta_steps 0.
  PrioritizedReplayBuffer(size_t capacity, int obs_dim, int act_dim, uint64_t seed,
                          const PrioritizedReplayConfig& config = PrioritizedReplayConfig());

  /// Stores the transition at the largest priority seen so far (1 before any update), so every new transition
  /// is replayed at least about once before its TD error is known.
  size_t add(const Eigen::Ref<const Eigen::VectorXf>& obs, const Eigen::Ref<const Eigen::VectorXf>& action,
             float reward, const Eigen::Ref<const Eigen::VectorXf>& next_obs, bool terminated, bool truncated) override;

  using ReplayBuffer::sample;
  /// Stratified proportional sampling: the total priority is split into batch_size equal segments and one slot
  /// is drawn uniformly (by mass) in each. `out.weights` = (N P(i))^-beta / max_j (N P(j))^-beta, the max taken
  /// over the smallest stored priority (as baselines does), so weights are <= 1 and only scale the loss down.
  void sample(size_t batch_size, Batch& out) override;

  /// p_i = (|td_i| + epsilon)^alpha for each slot in `indices` (as returned in Batch::indices); raises the max
  /// priority. Throws ShapeError on a length mismatch and InvalidArgument on a non-finite td error or a slot
  /// that holds no transition; nothing is changed then.
  void updatePriorities(const std::vector<size_t>& indices, const Eigen::Ref<const Eigen::VectorXf>& td_errors);

  /// The schedule beta0 + min(step / beta_steps, 1) * (1 - beta0): 1 from beta_steps on.
  double betaAt(uint64_t step) const;
  /// The beta sample() uses; agents call setBeta(betaAt(step)) before sampling. Throws outside [0, 1].
  void setBeta(double beta);
  double beta() const { return beta_; }
  double alpha() const { return config_.alpha; }
  const PrioritizedReplayConfig& config() const { return config_; }

  /// The stored priority p_i (after the alpha power) of a slot < size().
  double priorityAt(size_t slot) const;
  /// The largest priority seen so far (after the alpha power).
  double maxPriority() const { return max_priority_; }

  void clear() override;

  /// The base section, then priorities, max priority and beta. Without content the priorities are left out
  /// and a load ends empty.
  void save(BinaryWriter& out, bool include_content = true) const override;
  /// Also requires alpha and epsilon to match: the stored priorities are powers of alpha.
  void load(BinaryReader& in) override;

private:
  PrioritizedReplayConfig config_;
  double beta_;
  double max_priority_ = 1.0;  // after the alpha power; 1^alpha = 1, as baselines starts
  SumTree sum_tree_;
  MinTree min_tree_;
};

}  // namespace rl
}  // namespace snake_rl
