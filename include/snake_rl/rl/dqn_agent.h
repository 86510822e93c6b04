// DQN (Mnih et al. 2015) for discrete action spaces, with the three extensions of the thesis each switchable:
// Double DQN targets (van Hasselt et al. 2016), proportional prioritized replay (Schaul et al. 2016) and the
// dueling Q head (Wang et al. 2016). Continuous envs reach it through env::DiscretizeAction.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/env/env.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/rl/prioritized_replay_buffer.h"
#include "snake_rl/rl/replay_buffer.h"

namespace snake_rl::rl
{
/// Every hyperparameter of DQN, mirrored key for key by the `agent:` section of config/dqn_*.yaml.
/// Defaults are our tuned CartPole-v0 settings (config/dqn_cartpole.yaml); the thesis's are in config/thesis/.
struct DqnConfig
{
  // network
  std::vector<int> hidden_sizes = {64, 64};  // hidden layer widths of the Q-network; empty: linear Q
  std::string activation = "relu";           // hidden activation: relu | tanh | identity
  std::string init = "fan_in_uniform";       // weight init: fan_in_uniform (PyTorch's Linear) | orthogonal

  // optimization
  double learning_rate = 1e-3;  // Adam step size
  double adam_epsilon = 1e-8;   // Adam's epsilon (SB3's DQN and PyTorch use 1e-8)
  std::string loss = "mse";     // TD loss on Q(s, a): mse | huber (smooth L1 at huber_delta)
  double huber_delta = 1.0;     // Huber's quadratic-to-linear threshold (smooth L1 at 1)
  double max_grad_norm = 10.0;  // global gradient-norm clip per update; 0 turns clipping off
  double gamma = 0.99;          // discount factor

  // replay and update schedule (all counted in training env steps)
  uint64_t buffer_size = 50000;           // replay capacity (transitions)
  uint64_t learning_starts = 300;         // env steps collected before the first update
  int batch_size = 64;                    // transitions per gradient step
  int train_frequency = 1;                // env steps between update rounds
  int gradient_steps = 1;                 // gradient steps per update round
  uint64_t target_update_interval = 100;  // env steps between target updates
  double tau = 1.0;                       // target = tau online + (1 - tau) target at each target update: 1 is
                                          // the hard copy; tau < 1 with interval 1 is a soft update every step

  // exploration: epsilon-greedy, linear from start to end over decay_steps, then constant
  double epsilon_start = 1.0;           // epsilon at step 0
  double epsilon_end = 0.01;            // epsilon from epsilon_decay_steps on (equal to start: constant)
  uint64_t epsilon_decay_steps = 2000;  // env steps of the linear decay; 0: epsilon_end from the start

  // extensions
  bool double_dqn = true;   // target r + gamma Q_target(s', argmax_a Q_online(s', a)) instead of max_a Q_target
  bool dueling = true;      // dueling head Q = V + A - mean(A) as the last layer
  bool prioritized = true;  // proportional prioritized replay with importance-weighted loss

  // prioritized replay (used when prioritized is true)
  double prioritized_alpha = 0.6;           // priority exponent: 0 uniform, 1 fully proportional
  double prioritized_beta0 = 0.4;           // importance-sampling exponent at step 0, annealed linearly to 1
  uint64_t prioritized_beta_steps = 50000;  // env steps over which beta reaches 1
  double prioritized_epsilon = 1e-6;        // added to |TD error| so no transition gets probability 0

  template <class V>
  void visit(V& v)
  {
    v("hidden_sizes", hidden_sizes, "hidden layer widths of the Q-network (empty: linear)");
    v("activation", activation, "hidden activation: relu | tanh | identity");
    v("init", init, "weight init: fan_in_uniform | orthogonal");
    v("learning_rate", learning_rate, "Adam step size");
    v("adam_epsilon", adam_epsilon, "Adam epsilon");
    v("loss", loss, "TD loss: huber | mse");
    v("huber_delta", huber_delta, "Huber loss threshold");
    v("max_grad_norm", max_grad_norm, "gradient-norm clip per update (0: off)");
    v("gamma", gamma, "discount factor");
    v("buffer_size", buffer_size, "replay capacity (transitions)");
    v("learning_starts", learning_starts, "env steps before the first update");
    v("batch_size", batch_size, "transitions per gradient step");
    v("train_frequency", train_frequency, "env steps between update rounds");
    v("gradient_steps", gradient_steps, "gradient steps per update round");
    v("target_update_interval", target_update_interval, "env steps between target-network updates");
    v("tau", tau, "target update weight (1: hard copy)");
    v("epsilon_start", epsilon_start, "exploration epsilon at step 0");
    v("epsilon_end", epsilon_end, "exploration epsilon after the decay");
    v("epsilon_decay_steps", epsilon_decay_steps, "env steps of the linear epsilon decay");
    v("double_dqn", double_dqn, "Double DQN targets");
    v("dueling", dueling, "dueling Q head");
    v("prioritized", prioritized, "proportional prioritized replay");
    v("prioritized_alpha", prioritized_alpha, "prioritized replay: priority exponent");
    v("prioritized_beta0", prioritized_beta0, "prioritized replay: initial importance exponent");
    v("prioritized_beta_steps", prioritized_beta_steps, "prioritized replay: env steps to anneal beta to 1");
    v("prioritized_epsilon", prioritized_epsilon, "prioritized replay: added to |TD error|");
  }

  /// Throws ConfigError naming the first bad key ("agent.batch_size: must be positive, got 0").
  void validate() const;
};

class DqnAgent : public Agent
{
public:
  /// Throws ConfigError for a bad config, InvalidArgument for a non-Discrete action space (wrap continuous envs
  /// in env::DiscretizeAction) or a non-Box observation space.
  DqnAgent(const DqnConfig& config, const env::Space& observation_space, const env::Space& action_space, uint64_t seed);

  std::string algorithm() const override { return "dqn"; }

  /// Greedy (lowest index on ties, no random draw) without `explore`; epsilon-greedy from the agent's Rng with it.
  Eigen::VectorXd act(const Eigen::VectorXd& obs, bool explore) override;
  /// Stores the transition, then runs `gradient_steps` updates every `train_frequency` steps from
  /// `learning_starts` on and updates the target network every `target_update_interval` steps.
  void observe(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
               const Eigen::VectorXd& next_obs, bool terminated, bool truncated) override;
  /// "losses/q_loss", "losses/q_values", "charts/epsilon", "charts/beta" (prioritized), "charts/updates".
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return steps_; }
  /// Transitions of parallel envs are independent samples: act/observe per env (the default path).
  int maxParallelEnvs() const override { return kMaxParallelEnvs; }

  void save(BinaryWriter& out, const SaveOptions& options) const override;
  void load(BinaryReader& in) override;

  // ---- inspection and test hooks ----

  /// The schedule: epsilon_start + min(step / epsilon_decay_steps, 1) (epsilon_end - epsilon_start).
  double epsilonAt(uint64_t step) const;
  double epsilon() const { return epsilonAt(steps_); }
  /// Q(obs, .) of the online network (num_actions).
  Eigen::VectorXd qValues(const Eigen::VectorXd& obs);
  /// TD targets of a batch: r + gamma (1 - terminated) Q_target(s', a*), with a* = argmax Q_online(s', .)
  /// (double_dqn) or argmax Q_target(s', .). Truncated transitions bootstrap. Uses the networks as they are.
  void computeTargets(const Batch& batch, Eigen::VectorXf& targets);
  /// One gradient step on a batch sampled from the replay buffer (what observe() runs when due).
  void update();

  const DqnConfig& config() const { return config_; }
  int numActions() const { return num_actions_; }
  uint64_t updates() const { return updates_; }
  nn::Mlp<float>& onlineNetwork() { return online_; }
  const nn::Mlp<float>& onlineNetwork() const { return online_; }
  nn::Mlp<float>& targetNetwork() { return target_; }
  const nn::Mlp<float>& targetNetwork() const { return target_; }
  const nn::Adam<float>& optimizer() const { return adam_; }
  ReplayBuffer& replay() { return *replay_; }
  const ReplayBuffer& replay() const { return *replay_; }
  /// The replay buffer as prioritized, or nullptr when `prioritized` is off.
  PrioritizedReplayBuffer* prioritizedReplay() { return prioritized_; }
  /// The batch and TD errors (Q(s, a) - target) of the last update.
  const Batch& lastBatch() const { return batch_; }
  const Eigen::VectorXf& lastTdErrors() const { return td_errors_; }

private:
  int greedyAction(const Eigen::VectorXd& obs);

  DqnConfig config_;
  int obs_dim_;
  int num_actions_;
  nn::Mlp<float> online_;
  nn::Mlp<float> target_;
  nn::Adam<float> adam_;
  std::unique_ptr<ReplayBuffer> replay_;
  PrioritizedReplayBuffer* prioritized_ = nullptr;  // replay_ viewed as prioritized, when it is
  Rng rng_;                                         // exploration draws only

  uint64_t steps_ = 0;    // training transitions observed
  uint64_t updates_ = 0;  // gradient steps taken
  // Metrics of the last update; NaN before the first.
  double last_loss_;
  double last_q_mean_;

  // Reused buffers: nothing on the per-step path allocates after the first update.
  Eigen::MatrixXf obs_f_;       // (obs_dim x 1) act() input
  Eigen::VectorXf next_obs_f_;  // (obs_dim) observe() conversion
  Eigen::VectorXf action_f_;    // (1)
  Batch batch_;                 // sampled minibatch
  Eigen::MatrixXf q_next_;      // (num_actions x B) Q_target(s', .)
  Eigen::VectorXf targets_;     // (B)
  Eigen::MatrixXf q_taken_;     // (1 x B) Q_online(s, a)
  Eigen::MatrixXf target_row_;  // (1 x B) targets as a row for the loss
  Eigen::MatrixXf loss_grad_;   // (1 x B) dL/dQ(s, a)
  Eigen::MatrixXf grad_q_;      // (num_actions x B) dL/dQ(s, .)
  Eigen::VectorXf td_errors_;   // (B)
};

}  // namespace snake_rl::rl
