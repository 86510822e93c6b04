// DQN's hyperparameters: the `agent:` section of config/dqn_*.yaml, key for key, with the checks that refuse a bad
// value before anything is built.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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

}  // namespace snake_rl::rl
