// DDPG's hyperparameters: the `agent:` section of config/ddpg_*.yaml, key for key, with the checks that refuse a bad
// value before anything is built.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace snake_rl::rl
{
/// Every DDPG hyperparameter. The defaults are our tuned Pendulum setting (config/ddpg_pendulum.yaml);
/// config/thesis/ddpg_*.yaml set the thesis's table (200-200 layers, batch 32, lr 1e-4 / 1e-3, tau 0.001).
struct DdpgConfig
{
  // ---- networks ----
  std::vector<int> actor_hidden{128, 128};   // hidden layer widths of the actor (tanh output, scaled to the bounds)
  std::vector<int> critic_hidden{128, 128};  // hidden widths of the critic; the action joins the second layer's input
  std::string activation = "relu";           // hidden activation of both networks: relu | tanh
  double final_layer_init = 3e-3;            // the last layers start in U(-x, x) (the paper: 3e-3), so early
                                             // actions are near 0 and early Q near 0
  // ---- optimization ----
  double actor_lr = 1e-4;            // Adam step size of the actor (the paper; 1e-3 saturates the tanh early)
  double critic_lr = 1e-3;           // Adam step size of the critic
  double gamma = 0.99;               // discount factor
  double tau = 0.005;                // soft target update rate after each gradient step
  double critic_weight_decay = 0.0;  // L2 penalty on the critic's weights (the paper: 1e-2), 0 for none
  double max_grad_norm = 0.0;        // global gradient-norm clip of each network, 0 for none
  double reward_scale = 1.0;         // rewards are multiplied by this in the critic target
  // ---- TD3's three fixes (Fujimoto et al. 2018), each off by default (plain DDPG) ----
  bool twin_critics = false;       // two critics; the target takes the smaller of the two target critics' values
  int policy_delay = 1;            // critic steps per actor step; the targets move on the actor's steps only
  double target_noise = 0.0;       // target policy smoothing: Gaussian stddev added to mu'(s') ([-1, 1] units)
  double target_noise_clip = 0.5;  // the smoothing noise is clipped to +-this before it is added
  // ---- replay and schedule ----
  uint64_t buffer_size = 1000000;   // replay capacity (transitions), allocated up front
  uint64_t learning_starts = 1000;  // no gradient step before this many observed transitions
  int batch_size = 128;             // minibatch size of every gradient step
  int train_frequency = 1;          // observed transitions between training rounds
  int gradient_steps = 1;           // gradient steps per training round
  uint64_t random_steps = 1000;     // the first steps act uniformly at random in the action box
  // ---- observations ----
  bool normalize_observations = false;  // running mean/std normalization, updated from training transitions
  double observation_clip = 5.0;        // normalized observations are clipped to +-this
  // ---- exploration ----
  std::string noise = "ou";                 // ou | gaussian | param | none, in the actor's [-1, 1] units
  double ou_theta = 0.15;                   // OU mean-reversion rate (the paper)
  double ou_sigma = 0.2;                    // OU diffusion scale (the paper)
  double ou_dt = 1e-2;                      // OU time step (baselines' OrnsteinUhlenbeckActionNoise)
  double gaussian_sigma = 0.1;              // stddev of the Gaussian action noise
  double param_noise_initial_stddev = 0.1;  // parameter stddev before any adaptation
  double param_noise_target = 0.2;          // desired action-space distance of the perturbed actor
  double param_noise_adoption = 1.01;       // multiplicative adaptation step (> 1)
  int param_noise_adapt_every = 50;         // steps between adaptations (baselines: 50)
  int param_noise_reperturb_every = 0;      // also re-perturb every this many steps (0: only at episode start)

  template <class V>
  void visit(V& v)
  {
    v("actor_hidden", actor_hidden, "actor hidden layer widths");
    v("critic_hidden", critic_hidden, "critic hidden layer widths (the action enters at the second layer)");
    v("activation", activation, "hidden activation: relu | tanh");
    v("final_layer_init", final_layer_init, "last layers start in U(-x, x)");
    v("actor_lr", actor_lr, "actor Adam learning rate");
    v("critic_lr", critic_lr, "critic Adam learning rate");
    v("gamma", gamma, "discount factor");
    v("tau", tau, "soft target update rate");
    v("critic_weight_decay", critic_weight_decay, "L2 weight decay of the critic (0: none)");
    v("max_grad_norm", max_grad_norm, "gradient-norm clip per network (0: none)");
    v("reward_scale", reward_scale, "reward multiplier in the critic target");
    v("twin_critics", twin_critics, "clipped double Q: two critics, the target takes their minimum");
    v("policy_delay", policy_delay, "critic steps per actor and target step");
    v("target_noise", target_noise, "stddev of the noise on the target action (0: none)");
    v("target_noise_clip", target_noise_clip, "clip of the target action noise");
    v("buffer_size", buffer_size, "replay capacity");
    v("learning_starts", learning_starts, "transitions before the first gradient step");
    v("batch_size", batch_size, "minibatch size");
    v("train_frequency", train_frequency, "steps between training rounds");
    v("gradient_steps", gradient_steps, "gradient steps per training round");
    v("random_steps", random_steps, "initial steps with uniformly random actions");
    v("normalize_observations", normalize_observations, "running mean/std observation normalization");
    v("observation_clip", observation_clip, "clip of normalized observations");
    v("noise", noise, "exploration: ou | gaussian | param | none");
    v("ou_theta", ou_theta, "OU mean reversion");
    v("ou_sigma", ou_sigma, "OU scale");
    v("ou_dt", ou_dt, "OU time step");
    v("gaussian_sigma", gaussian_sigma, "Gaussian noise stddev");
    v("param_noise_initial_stddev", param_noise_initial_stddev, "initial parameter-noise stddev");
    v("param_noise_target", param_noise_target, "target action-space distance");
    v("param_noise_adoption", param_noise_adoption, "adaptation factor (> 1)");
    v("param_noise_adapt_every", param_noise_adapt_every, "steps between adaptations");
    v("param_noise_reperturb_every", param_noise_reperturb_every, "steps between re-perturbations (0: per episode)");
  }

  /// Throws ConfigError naming the first bad key ("agent.tau: must be in (0, 1], got 0").
  void validate() const;
};

}  // namespace snake_rl::rl
