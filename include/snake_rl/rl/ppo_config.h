// PPO's hyperparameters: the `agent:` section of config/ppo_*.yaml, key for key, with the checks that refuse a bad
// value before anything is built, and the std modes those keys choose between.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace snake_rl::rl
{
/// How the policy's std is chosen (agent.std_mode). The values are written into checkpoints: append only.
enum class PpoStdMode
{
  Learned,   // a trained state-independent log std
  Fixed,     // agent.fixed_std, never trained
  Uniform,   // per trajectory, uniform in [uniform_std_low, uniform_std_high]
  Normal,    // per trajectory, normal around normal_std_mean, at least normal_std_min
  Adaptive,  // one std scaled after each update by how far the policy moved
  Morph,     // a normal-uniform mixture whose weight follows a schedule or the policy's move
};

/// The mode named by agent.std_mode; ConfigError for an unknown name, listing the known ones.
PpoStdMode ppoStdMode(const std::string& name);

/// Every hyperparameter of PPO, mirrored key for key by the `agent:` section of config/ppo_*.yaml. Defaults
/// are our swimmer settings (config/ppo_swimmer.yaml); the thesis's are in config/thesis/ppo_*.yaml.
struct PpoConfig
{
  // networks
  std::vector<int> actor_hidden_sizes = {64, 64};   // hidden widths of the policy-mean network
  std::vector<int> critic_hidden_sizes = {64, 64};  // hidden widths of the value network
  std::string activation = "tanh";                  // hidden activation of both: tanh | relu | identity
  std::string init = "orthogonal";  // orthogonal (gains sqrt(2) hidden, 0.01 actor out, 1 critic out, zero biases,
                                    // as the PPO implementations) | fan_in_uniform (PyTorch's Linear default)
  double log_std_init = 0.0;        // initial log std of the learned mode (std 1)

  // rollouts
  int n_steps = 2048;        // transitions per rollout; with rollout_episodes > 0 the buffer capacity
  int rollout_episodes = 0;  // > 0: update after this many finished episodes (the thesis's "5 trajectories"),
                             // or when n_steps transitions are stored, whichever comes first

  // optimization
  double lr_actor = 3e-4;           // Adam step size of the actor
  double lr_critic = 3e-4;          // Adam step size of the critic
  bool anneal_lr = false;           // both step sizes fall linearly to 0 over anneal_steps transitions
  uint64_t anneal_steps = 1000000;  // the planned training length for annealing (the run's total_steps)
  double adam_epsilon = 1e-5;       // Adam's epsilon (SB3's and CleanRL's PPO use 1e-5)
  int n_epochs = 10;                // passes over each rollout
  int minibatch_size = 64;          // samples per gradient step (the last minibatch of an epoch holds the rest)
  double gamma = 0.9999;            // discount factor: the swimmer needs the long horizon
  double gae_lambda = 0.99;         // GAE lambda: 0 one-step TD, 1 Monte Carlo (0.95 stalls the swimmer at 150)
  double clip_range = 0.2;          // the surrogate clips the probability ratio to [1 - clip, 1 + clip]
  double clip_range_vf = 0.0;       // > 0: value clipping around the rollout's values (baselines' max form); 0 off
  double ent_coef = 0.003;          // entropy bonus weight in the policy loss (learned std only)
  double max_grad_norm = 0.5;       // global gradient-norm clip, per network and step; 0 off
  double target_kl = 0.0;           // > 0: stop the update's epochs once approx KL > 1.5 target_kl (SB3); 0 off
  bool normalize_advantage = true;  // advantages to zero mean, unit std per minibatch

  // normalization (SB3's VecNormalize inside the agent; statistics from training transitions only)
  bool normalize_observations = true;  // running mean/std of observations, frozen in predict()
  double obs_clip = 10.0;              // normalized observations are clipped to +-obs_clip
  bool normalize_reward = true;        // rewards divided by a running std of the discounted return
  double reward_clip = 10.0;           // scaled rewards are clipped to +-reward_clip

  // policy std
  std::string std_mode = "learned";  // learned | fixed | uniform | normal | adaptive | morph (uniform, normal: one
                                     // std for every action dimension, drawn per trajectory at episodeStart(env);
                                     // adaptive and morph: below; only the mean trains in every mode but learned)
  double fixed_std = 1.0;            // fixed: the std of every action dimension
  double uniform_std_low = 0.5;      // uniform: std ~ U[low, high) at every episode start
  double uniform_std_high = 1.5;
  double normal_std_mean = 1.0;  // normal: std ~ N(mean, stddev) at every episode start,
  double normal_std_stddev = 0.5;
  double normal_std_min = 0.05;  // clipped below at this positive minimum
  // adaptive (the thesis's proposed trust-region rule): the std starts at fixed_std; after each update the policy's
  // move is measured as the RMS change of the policy mean over the rollout's observations (action units, so it
  // does not depend on the std itself). Below the target the std grows by the rate, above it shrinks by it
  // (Plappert et al.'s rule for parameter noise), within [min, max].
  double adaptive_move_target = 0.05;
  double adaptive_std_rate = 1.05;
  double adaptive_std_min = 0.05;
  double adaptive_std_max = 2.0;
  // morph (the thesis's second proposal): the action distribution is, per dimension, a mixture of a normal of std
  // morph_std around the mean and the uniform over the action box (nn::NormalUniformMixture); the uniform weight w
  // is the exploration rate. morph_drive adaptive: after each update the odds w / (1 - w) grow by morph_rate when
  // the policy's move (as in adaptive) was below morph_move_target and shrink by it otherwise, within
  // [morph_weight_min, morph_weight_max]; schedule: w goes linearly from morph_weight_init to morph_weight_final
  // over anneal_steps transitions, set after each update, and stays there. w starts at morph_weight_init.
  // The move target is smaller than the adaptive std's: the mean moves on the normal part's samples, whose std
  // (0.2) is below the adaptive std's (0.4-0.6 on the swimmer), and the move scales with it.
  std::string morph_drive = "adaptive";
  double morph_move_target = 0.02;
  double morph_std = 0.2;
  double morph_weight_init = 0.2;
  double morph_weight_final = 0.0;
  double morph_weight_min = 0.01;
  double morph_weight_max = 0.9;
  double morph_rate = 1.1;

  template <class V>
  void visit(V& v)
  {
    v("actor_hidden_sizes", actor_hidden_sizes, "hidden layer widths of the actor (policy mean)");
    v("critic_hidden_sizes", critic_hidden_sizes, "hidden layer widths of the critic (value)");
    v("activation", activation, "hidden activation: tanh | relu | identity");
    v("init", init, "weight init: orthogonal | fan_in_uniform");
    v("log_std_init", log_std_init, "initial log std (learned mode)");
    v("n_steps", n_steps, "transitions per rollout (buffer capacity with rollout_episodes)");
    v("rollout_episodes", rollout_episodes, "> 0: update after this many finished episodes");
    v("lr_actor", lr_actor, "actor Adam step size");
    v("lr_critic", lr_critic, "critic Adam step size");
    v("anneal_lr", anneal_lr, "anneal both step sizes linearly to 0 over anneal_steps");
    v("anneal_steps", anneal_steps, "planned training transitions for annealing");
    v("adam_epsilon", adam_epsilon, "Adam epsilon");
    v("n_epochs", n_epochs, "passes over each rollout");
    v("minibatch_size", minibatch_size, "samples per gradient step");
    v("gamma", gamma, "discount factor");
    v("gae_lambda", gae_lambda, "GAE lambda");
    v("clip_range", clip_range, "surrogate ratio clip");
    v("clip_range_vf", clip_range_vf, "value clip around the rollout values (0: off)");
    v("ent_coef", ent_coef, "entropy bonus weight");
    v("max_grad_norm", max_grad_norm, "gradient-norm clip per network (0: off)");
    v("target_kl", target_kl, "early stop once approx KL > 1.5 target_kl (0: off)");
    v("normalize_advantage", normalize_advantage, "normalize advantages per minibatch");
    v("normalize_observations", normalize_observations, "running observation normalization");
    v("obs_clip", obs_clip, "clip of normalized observations");
    v("normalize_reward", normalize_reward, "scale rewards by the running std of the discounted return");
    v("reward_clip", reward_clip, "clip of scaled rewards");
    v("std_mode", std_mode, "policy std: learned | fixed | uniform | normal | adaptive | morph");
    v("fixed_std", fixed_std, "fixed mode: the std; adaptive mode: the initial std");
    v("uniform_std_low", uniform_std_low, "uniform mode: lowest std");
    v("uniform_std_high", uniform_std_high, "uniform mode: highest std");
    v("normal_std_mean", normal_std_mean, "normal mode: mean of the sampled std");
    v("normal_std_stddev", normal_std_stddev, "normal mode: stddev of the sampled std");
    v("normal_std_min", normal_std_min, "normal mode: lower clip of the sampled std");
    v("adaptive_move_target", adaptive_move_target, "adaptive mode: target RMS move of the policy mean per update");
    v("adaptive_std_rate", adaptive_std_rate, "adaptive mode: std factor per update (> 1)");
    v("adaptive_std_min", adaptive_std_min, "adaptive mode: lowest std");
    v("adaptive_std_max", adaptive_std_max, "adaptive mode: highest std");
    v("morph_drive", morph_drive, "morph mode: what sets the uniform weight: adaptive | schedule");
    v("morph_std", morph_std, "morph mode: std of the normal part");
    v("morph_move_target", morph_move_target, "morph adaptive drive: target RMS move of the policy mean per update");
    v("morph_weight_init", morph_weight_init, "morph mode: initial uniform weight, in [0, 1)");
    v("morph_weight_final", morph_weight_final, "morph schedule: uniform weight at anneal_steps, in [0, 1)");
    v("morph_weight_min", morph_weight_min, "morph adaptive drive: lowest uniform weight (> 0)");
    v("morph_weight_max", morph_weight_max, "morph adaptive drive: highest uniform weight (< 1)");
    v("morph_rate", morph_rate, "morph adaptive drive: factor on the weight's odds per update (> 1)");
  }

  /// Throws ConfigError naming the first bad key ("agent.clip_range: must be positive, got 0").
  void validate() const;
};

}  // namespace snake_rl::rl
