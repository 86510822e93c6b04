// DQN (Mnih et al. 2015) for discrete action spaces, with the three extensions of the thesis each switchable:
// Double DQN targets (van Hasselt et al. 2016), proportional prioritized replay (Schaul et al. 2016) and the
// dueling Q head (Wang et al. 2016). Continuous envs reach it through env::DiscretizeAction. The config is in
// dqn_config.h, the Q-network in dqn_model.h.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/env/env.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/rl/dqn_config.h"
#include "snake_rl/rl/dqn_model.h"
#include "snake_rl/rl/prioritized_replay_buffer.h"
#include "snake_rl/rl/replay_buffer.h"

namespace snake_rl::rl
{
class DqnAgent : public PerEnvAgent
{
public:
  /// Throws ConfigError for a bad config, InvalidArgument for a non-Discrete action space (wrap continuous envs
  /// in env::DiscretizeAction) or a non-Box observation space.
  DqnAgent(const DqnConfig& config, const env::Space& observation_space, const env::Space& action_space, uint64_t seed);

  std::string algorithm() const override { return "dqn"; }

  /// "losses/q_loss", "losses/q_values", "charts/epsilon", "charts/beta" (prioritized), "charts/updates".
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return s_.steps; }

  void save(BinaryWriter& out, const SaveOptions& options) const override;
  void load(BinaryReader& in) override;

  // ---- inspection and test hooks ----

  /// The schedule: epsilon_start + min(step / epsilon_decay_steps, 1) (epsilon_end - epsilon_start).
  double epsilonAt(uint64_t step) const;
  double epsilon() const { return epsilonAt(s_.steps); }
  /// Q(obs, .) of the online network (num_actions).
  Eigen::VectorXd qValues(const Eigen::VectorXd& obs);
  /// TD targets of a batch: r + gamma (1 - terminated) Q_target(s', a*), with a* = argmax Q_online(s', .)
  /// (double_dqn) or argmax Q_target(s', .). Truncated transitions bootstrap. Uses the networks as they are.
  void computeTargets(const Batch& batch, Eigen::VectorXf& targets);
  /// One gradient step on a batch sampled from the replay buffer (what observe() runs when due).
  void update();

  const DqnConfig& config() const { return config_; }
  int numActions() const { return num_actions_; }
  uint64_t updates() const { return s_.updates; }
  nn::Mlp<float>& onlineNetwork() { return s_.online; }
  const nn::Mlp<float>& onlineNetwork() const { return s_.online; }
  nn::Mlp<float>& targetNetwork() { return s_.target; }
  const nn::Mlp<float>& targetNetwork() const { return s_.target; }
  const nn::Adam<float>& optimizer() const { return s_.adam; }
  ReplayBuffer& replay() { return *replay_; }
  const ReplayBuffer& replay() const { return *replay_; }
  /// The replay buffer as prioritized, or nullptr when `prioritized` is off.
  PrioritizedReplayBuffer* prioritizedReplay() { return prioritized_; }
  /// The batch and TD errors (Q(s, a) - target) of the last update.
  const Batch& lastBatch() const { return batch_; }
  const Eigen::VectorXf& lastTdErrors() const { return td_errors_; }

protected:
  /// Greedy (lowest index on ties, no random draw) without `explore`; epsilon-greedy from the agent's Rng with
  /// it, in training and in an exploring evaluation alike.
  void actOne(const Column& obs, bool explore, bool training, ColumnOut action) override;
  /// Stores the transition, then runs `gradient_steps` updates every `train_frequency` steps from
  /// `learning_starts` on and updates the target network every `target_update_interval` steps.
  void observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs, bool terminated,
                  bool truncated) override;

private:
  int greedyAction(const Eigen::Ref<const Eigen::VectorXd>& obs);

  DqnConfig config_;
  int obs_dim_;
  int num_actions_;
  // Everything a checkpoint holds but the replay buffer: one field list (visitState) for save and load; load
  // reads into a copy and commits it once the replay buffer has loaded too.
  struct State
  {
    nn::Mlp<float> online;
    nn::Mlp<float> target;
    nn::Adam<float> adam;
    Rng rng;  // exploration draws only

    uint64_t steps = 0;    // training transitions observed
    uint64_t updates = 0;  // gradient steps taken
    // Metrics of the last update; NaN before the first.
    double last_loss = std::numeric_limits<double>::quiet_NaN();
    double last_q_mean = std::numeric_limits<double>::quiet_NaN();
  };
  static State initialState(const DqnConfig& config, int obs_dim, int num_actions, uint64_t seed);
  /// The checkpoint's field list, in order: the sizes this agent expects, then `s` (this agent's state when
  /// saving, a copy of it when loading), for StateWriter and StateReader (common/state_archive.h).
  template <typename S, typename Archive>
  void visitState(S& s, Archive& a) const;

  State s_;
  std::unique_ptr<ReplayBuffer> replay_;
  PrioritizedReplayBuffer* prioritized_ = nullptr;  // replay_ viewed as prioritized, when it is

  // Reused buffers: nothing on the per-step path allocates after the first update.
  Eigen::MatrixXf obs_f_;       // (obs_dim x 1) acting input
  Eigen::VectorXf next_obs_f_;  // (obs_dim) observe() conversion
  Eigen::VectorXf action_f_;    // (1)
  Batch batch_;                 // sampled minibatch
  Eigen::MatrixXf q_next_;      // (num_actions x B) Q_target(s', .)
  Eigen::VectorXf targets_;     // (B)
  DqnLossWork loss_work_;       // Q(s, a) of the batch (q_taken), the targets as a row, dL/dQ(s, a)
  Eigen::MatrixXf grad_q_;      // (num_actions x B) dL/dQ(s, .)
  Eigen::VectorXf td_errors_;   // (B)
};

}  // namespace snake_rl::rl
