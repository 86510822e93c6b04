// On-policy rollout storage for PPO with GAE(gamma, lambda) (Schulman et al. 2016), in the shape of
// Stable-Baselines3's RolloutBuffer. `terminated` and `truncated` are kept apart and handled exactly: a
// termination bootstraps with 0, a truncation with the value of the cut episode's final observation (which the
// agent computes and passes to add()), and in both cases the GAE recursion stops at the episode boundary.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "snake_rl/common/random.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace rl
{
/// A minibatch gathered for a PPO update, one sample per column; `getBatch` reuses its storage.
struct RolloutBatch
{
  Eigen::MatrixXf obs;            // (obs_dim x M)
  Eigen::MatrixXf actions;        // (act_dim x M)
  Eigen::VectorXf old_values;     // (M) V(s) at collection time, for value clipping
  Eigen::VectorXf old_log_probs;  // (M) log pi_old(a|s)
  Eigen::VectorXf advantages;     // (M) GAE, not normalized (the agent normalizes per minibatch if configured)
  Eigen::VectorXf returns;        // (M) advantages + old_values, the value-function target
  std::vector<size_t> indices;    // (M) flat sample indices

  size_t size() const { return indices.size(); }
};

/// Room for up to n_steps steps of n_envs environments stepped together. Samples are stored time-major: step t of
/// env e is flat sample t * n_envs + e. A rollout may stop before n_steps (e.g. after a fixed number of
/// episodes); everything below then works on the steps() collected.
class RolloutBuffer
{
public:
  /// Throws InvalidArgument for zero sizes.
  RolloutBuffer(size_t n_steps, int obs_dim, int act_dim, uint64_t seed, size_t n_envs = 1);

  /// One step of all envs. `terminated`/`truncated` hold 0 or 1 per env (both 1 counts as terminated);
  /// `truncation_values` is V(final observation) per env and is read only where truncated and not terminated
  /// (pass zeros otherwise). Throws ShapeError on wrong sizes, InvalidArgument on NaN/Inf or flags other than
  /// 0/1, and InvalidArgument when full.
  void add(const Eigen::Ref<const Eigen::MatrixXf>& obs,                 // (obs_dim x n_envs)
           const Eigen::Ref<const Eigen::MatrixXf>& actions,             // (act_dim x n_envs)
           const Eigen::Ref<const Eigen::VectorXf>& rewards,             // (n_envs)
           const Eigen::Ref<const Eigen::VectorXf>& values,              // (n_envs) V(obs)
           const Eigen::Ref<const Eigen::VectorXf>& log_probs,           // (n_envs) log pi(action|obs)
           const Eigen::Ref<const Eigen::VectorXf>& terminated,          // (n_envs) 0/1
           const Eigen::Ref<const Eigen::VectorXf>& truncated,           // (n_envs) 0/1
           const Eigen::Ref<const Eigen::VectorXf>& truncation_values);  // (n_envs)

  /// Single-env form (n_envs must be 1).
  void add(const Eigen::Ref<const Eigen::VectorXf>& obs,     // (obs_dim)
           const Eigen::Ref<const Eigen::VectorXf>& action,  // (act_dim)
           float reward, float value, float log_prob, bool terminated, bool truncated, float truncation_value = 0.0f);

  /// GAE backwards over the collected steps:
  ///   next_value_t = 0 if terminated_t, truncation_value_t if truncated_t, else V(s_{t+1}) (last_values after
  ///   the last step); delta_t = r_t + gamma next_value_t - V(s_t);
  ///   A_t = delta_t + gamma lambda c_t A_{t+1}, with c_t = 0 at a termination or truncation, else 1;
  ///   returns_t = A_t + V(s_t).
  /// `last_values` (n_envs) is V of the observation each env would act on next; it is unused for an env whose
  /// last step ended its episode. Accumulates in double. Throws InvalidArgument when empty.
  void computeReturnsAndAdvantage(const Eigen::Ref<const Eigen::VectorXf>& last_values, double gamma,
                                  double gae_lambda);
  /// Single-env form.
  void computeReturnsAndAdvantage(float last_value, double gamma, double gae_lambda);

  /// A fresh random permutation of [0, size()) split into minibatches of `minibatch_size` (the last one holds
  /// the remainder). One call per epoch; draws from this buffer's RNG.
  std::vector<std::vector<size_t>> minibatchIndices(size_t minibatch_size);
  /// A random permutation of [0, size()) into `out` (Fisher-Yates on this buffer's RNG).
  void permutation(std::vector<size_t>& out);
  /// Gathers the samples `indices` (flat, < size()) into `out`. Throws InvalidArgument before
  /// computeReturnsAndAdvantage or for an index out of range.
  void getBatch(const std::vector<size_t>& indices, RolloutBatch& out) const;

  /// Starts a new rollout (storage is kept).
  void reset();

  size_t nSteps() const { return n_steps_; }
  size_t nEnvs() const { return n_envs_; }
  /// Steps collected so far (each holds n_envs samples).
  size_t steps() const { return steps_; }
  /// Samples collected so far: steps() * nEnvs().
  size_t size() const { return steps_ * n_envs_; }
  bool full() const { return steps_ == n_steps_; }
  bool advantagesReady() const { return advantages_ready_; }
  int obsDim() const { return obs_dim_; }
  int actDim() const { return act_dim_; }

  void seed(uint64_t seed) { rng_.seed(seed); }

  // Views of the first size() samples.
  Eigen::Ref<const Eigen::MatrixXf> observations() const;  // (obs_dim x size)
  Eigen::Ref<const Eigen::MatrixXf> actions() const;       // (act_dim x size)
  Eigen::Ref<const Eigen::VectorXf> rewards() const;       // (size)
  Eigen::Ref<const Eigen::VectorXf> values() const;        // (size)
  Eigen::Ref<const Eigen::VectorXf> logProbs() const;      // (size)
  Eigen::Ref<const Eigen::VectorXf> advantages() const;    // (size), valid once advantagesReady()
  Eigen::Ref<const Eigen::VectorXf> returns() const;       // (size), valid once advantagesReady()

  /// Sizes, the collected steps (with advantages if computed) and the RNG, so a run checkpointed mid-rollout
  /// continues exactly.
  void save(BinaryWriter& out) const;
  /// Throws SerializationError naming what mismatched and leaves this object untouched.
  void load(BinaryReader& in);

private:
  size_t n_steps_;
  size_t n_envs_;
  int obs_dim_;
  int act_dim_;
  size_t steps_ = 0;
  bool advantages_ready_ = false;
  Rng rng_;

  Eigen::MatrixXf obs_;                // (obs_dim x n_steps * n_envs)
  Eigen::MatrixXf actions_;            // (act_dim x n_steps * n_envs)
  Eigen::VectorXf rewards_;            // (n_steps * n_envs)
  Eigen::VectorXf values_;             // (n_steps * n_envs)
  Eigen::VectorXf log_probs_;          // (n_steps * n_envs)
  Eigen::VectorXf terminated_;         // (n_steps * n_envs) 0/1
  Eigen::VectorXf truncated_;          // (n_steps * n_envs) 0/1
  Eigen::VectorXf truncation_values_;  // (n_steps * n_envs) V(final obs) where truncated
  Eigen::VectorXf advantages_;         // (n_steps * n_envs)
  Eigen::VectorXf returns_;            // (n_steps * n_envs)
};

}  // namespace rl
}  // namespace snake_rl
