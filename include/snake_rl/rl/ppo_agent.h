// PPO (Schulman et al. 2017) for Box action spaces: a Gaussian actor with a state-independent log std and a
// separate critic, each with its own Adam; clipped surrogate, GAE(gamma, lambda), minibatch epochs, and the
// switches that make it work on MuJoCo tasks (observation and reward normalization, advantage normalization,
// gradient-norm clipping, orthogonal init, learning-rate annealing, value clipping, KL early stop). The
// policy std has four modes: learned, fixed, and two per-trajectory sampled ones (uniform, normal) of the
// thesis, where only the mean is trained and every stored action keeps the std it was drawn with.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/common/running_mean_std.h"
#include "snake_rl/env/env.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/rl/rollout_buffer.h"

namespace snake_rl::rl
{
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
  bool normalize_observations = true;  // running mean/std of observations, frozen in deterministic act()
  double obs_clip = 10.0;              // normalized observations are clipped to +-obs_clip
  bool normalize_reward = true;        // rewards divided by a running std of the discounted return
  double reward_clip = 10.0;           // scaled rewards are clipped to +-reward_clip

  // policy std
  std::string std_mode = "learned";  // learned | fixed | uniform | normal | adaptive | morph (uniform, normal: one
                                     // std for every action dimension, drawn per trajectory at episodeStart();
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

/// Statistics of the clipped surrogate on a batch.
struct SurrogateStats
{
  double loss = 0.0;           // -mean(min(r A, clip(r, 1 - eps, 1 + eps) A))
  double approx_kl = 0.0;      // mean((r - 1) - log r), SB3's estimator of KL(old || new)
  double clip_fraction = 0.0;  // fraction of samples with |r - 1| > eps
};

/// The clipped surrogate of PPO with r = exp(new_log_probs - old_log_probs), and dL/dnew_log_probs (1 x M):
/// -A r / M where the min takes the unclipped term, 0 where the clip is active (A > 0 and r > 1 + eps, or
/// A < 0 and r < 1 - eps). Throws ShapeError on mismatched sizes.
SurrogateStats clippedSurrogate(const Eigen::Ref<const Eigen::RowVectorXf>& new_log_probs,
                                const Eigen::Ref<const Eigen::VectorXf>& old_log_probs,
                                const Eigen::Ref<const Eigen::VectorXf>& advantages, float clip_range,
                                Eigen::RowVectorXf& grad_new_log_probs);

/// The same loss for a diagonal Gaussian with per-sample mean and log std (act_dim x M each), with its
/// gradients w.r.t. both (act_dim x M): the helper the tests use to see which samples the clip silences.
SurrogateStats clippedSurrogateGaussian(const Eigen::MatrixXf& mean, const Eigen::MatrixXf& log_std,
                                        const Eigen::MatrixXf& actions, const Eigen::VectorXf& old_log_probs,
                                        const Eigen::VectorXf& advantages, float clip_range, Eigen::MatrixXf& grad_mean,
                                        Eigen::MatrixXf& grad_log_std);

class PpoAgent : public Agent
{
public:
  enum class StdMode
  {
    Learned,
    Fixed,
    Uniform,
    Normal,
    Adaptive,
    Morph,  // appended: the values are written into checkpoints
  };

  /// What policyLoss() computed on a batch.
  struct PolicyLossStats
  {
    SurrogateStats surrogate;  // the clipped surrogate alone ("losses/policy_loss")
    double entropy = 0.0;      // mean entropy of the batch's action distributions
    double total = 0.0;        // the differentiated loss: surrogate - ent_coef entropy (learned mode)
  };

  /// Throws ConfigError for a bad config, InvalidArgument for a Discrete action space or a non-Box
  /// observation space.
  PpoAgent(const PpoConfig& config, const env::Space& observation_space, const env::Space& action_space, uint64_t seed);

  std::string algorithm() const override { return "ppo"; }

  /// explore: a sample mean + std eps (eps from the agent's Rng; morph: a draw of the mixture), clipped to the
  /// action bounds for the env, while the unclipped sample, its log-prob and V(obs) are kept for observe(). With
  /// several training envs
  /// (setParallelEnvs) they act through actParallel, and an exploring act() is an evaluation's: the same kind of
  /// sample, nothing kept. Without explore: the mean, clipped; no random draw, no statistics touched.
  Eigen::VectorXd act(const Eigen::VectorXd& obs, bool explore) override;
  /// Stores the transition of the last act(obs, true) (InvalidArgument if there is none or `obs` differs),
  /// updates the normalizers, bootstraps a truncation with V(next_obs), and runs the update when the rollout
  /// is complete.
  void observe(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
               const Eigen::VectorXd& next_obs, bool terminated, bool truncated) override;
  /// Sampled std modes draw the std of the new trajectory here.
  void episodeStart() override;

  // Parallel envs: one trajectory per env in a time-major rollout (n_steps / n steps of n envs), one obs and
  // reward normalizer over all of them, per-env reward-scaler returns and per-env sampled stds. With n = 1 the
  // numbers are those of act/observe.
  int maxParallelEnvs() const override { return kMaxParallelEnvs; }
  /// Before the first transition only; n must divide agent.n_steps (ConfigError otherwise).
  void setParallelEnvs(int n) override;
  Eigen::MatrixXd actParallel(const Eigen::MatrixXd& obs) override;
  /// An interrupted column is stored as a truncation at its observation (reward 0, bootstrapped with V(obs)),
  /// so the env's trajectory ends at its last real state; it touches no normalizer.
  void observeParallel(const ParallelStep& step) override;
  void envEpisodeStart(int env) override;
  /// The required losses and charts of the last update (see agent.h), plus "charts/updates".
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return steps_; }

  void save(BinaryWriter& out, const SaveOptions& options) const override;
  void load(BinaryReader& in) override;

  // ---- inspection and test hooks ----

  /// Runs the PPO update on what the buffer holds (observe() calls it when the rollout is complete).
  void update();
  /// The policy loss of a batch under the current actor, with advantages normalized if configured; with
  /// `backward` the actor's gradients are zeroed and set to d total / d params. Sampled std modes read each
  /// sample's std through batch.indices (buffer positions).
  PolicyLossStats policyLoss(const RolloutBatch& batch, bool backward);
  /// The value loss mean((V - returns)^2) (with clip_range_vf: baselines' clipped form) of a batch; with
  /// `backward` the critic's gradients are zeroed and set to its gradient.
  double valueLoss(const RolloutBatch& batch, bool backward);
  /// V(obs) of the critic, obs normalized with the current (frozen) statistics.
  double value(const Eigen::VectorXd& obs);
  /// The policy mean for obs (unclipped), normalized as value().
  Eigen::VectorXd policyMean(const Eigen::VectorXd& obs);
  /// The std used for exploration now (act_dim): exp(log std) or the current trajectory's; in morph mode the
  /// mixture's (NormalUniformMixture::stddev).
  Eigen::VectorXd currentStd() const;
  /// Morph mode: the uniform weight w of the action distribution now.
  double morphWeight() const { return morph_weight_; }

  const PpoConfig& config() const { return config_; }
  StdMode stdMode() const { return std_mode_; }
  uint64_t updates() const { return updates_; }
  nn::Mlp<float>& actor() { return actor_; }
  const nn::Mlp<float>& actor() const { return actor_; }
  nn::Mlp<float>& critic() { return critic_; }
  const nn::Mlp<float>& critic() const { return critic_; }
  const nn::Adam<float>& actorOptimizer() const { return actor_adam_; }
  const nn::Adam<float>& criticOptimizer() const { return critic_adam_; }
  const RolloutBuffer& rolloutBuffer() const { return buffer_; }
  /// Per-sample log std of the stored actions (act_dim x buffer size), used by the sampled modes.
  Eigen::Ref<const Eigen::MatrixXf> sampleLogStd() const;
  /// The truncation value stored with the last truncated transition, and the last-step bootstrap of the
  /// last update (0 when the rollout ended an episode).
  float lastTruncationValue() const { return last_truncation_value_; }
  float lastBootstrapValue() const { return last_bootstrap_value_; }
  /// Finished episodes in the current rollout.
  int rolloutEpisodes() const { return rollout_episodes_done_; }
  /// Observation statistics (normalize_observations): mean, var and count.
  const Eigen::VectorXd& obsMean() const { return obs_stats_.mean(); }
  const Eigen::VectorXd& obsVar() const { return obs_stats_.var(); }
  double obsCount() const { return obs_stats_.count(); }

private:
  /// obs (raw) -> normalized float column, with the current statistics.
  void normalizeInto(const Eigen::VectorXd& obs, Eigen::MatrixXf& out) const;
  void normalizeColumn(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out) const;
  void updateObsStats(const Eigen::Ref<const Eigen::VectorXd>& obs);
  float scaleReward(int env, double reward, bool done);
  void sampleTrajectoryStd(int env);
  double stdSummary() const;
  /// After an update, how far it moved the policy mean: the RMS change over the rollout (adaptive modes).
  double policyMove();
  /// Adaptive mode, after an update: the std one rate step up or down from the move.
  void adaptStd(double move);
  /// Morph mode, after an update: the uniform weight from its drive.
  void driveMorph(double move);
  double criticValue(const Eigen::MatrixXf& obs_col);
  void applyLearningRate();
  /// Samples actions for pending_obs_ (all envs) and fills the pending transition.
  void actPending();
  /// Env `env`'s part of the pending step: normalizers, reward scaling, truncation value.
  void recordEnv(int env, double reward, const Eigen::Ref<const Eigen::VectorXd>& next_obs, bool terminated,
                 bool truncated, bool interrupted);
  /// Stores the recorded step of every env and updates when the rollout is complete.
  void commitStep();
  void resizeEnvState();

  PpoConfig config_;
  StdMode std_mode_;
  int obs_dim_;
  int act_dim_;
  Eigen::VectorXd act_low_;   // (act_dim)
  Eigen::VectorXd act_high_;  // (act_dim)
  Eigen::VectorXf box_low_;   // (act_dim) morph mode: the uniform part's box, the action bounds in float
  Eigen::VectorXf box_high_;  // (act_dim)

  nn::Mlp<float> actor_;  // Gaussian head: mean, then act_dim log-std parameters
  nn::Mlp<float> critic_;
  nn::Adam<float> actor_adam_;
  nn::Adam<float> critic_adam_;
  RolloutBuffer buffer_;
  Eigen::MatrixXf sample_log_std_;  // (act_dim x n_steps) log std each stored action was drawn with
  Rng rng_;                         // action and per-trajectory std draws

  // Normalizers (SB3's VecNormalize): observations, and the discounted return the rewards are scaled by.
  RunningMeanStd obs_stats_;  // (obs_dim)
  RunningMeanStd ret_stats_;  // (1)

  Eigen::VectorXf traj_log_std_;  // (n_envs) sampled modes: log std of each env's current trajectory
  double morph_weight_ = 0.0;     // morph mode: the uniform weight, constant between updates
  Eigen::VectorXd ret_;           // (n_envs) running discounted return of the reward scaler, per env
  uint64_t buffer_seed_ = 0;      // the rollout buffer's shuffling stream (rebuilt by setParallelEnvs)

  // The step in flight between act(explore) / actParallel and observe / observeParallel, one column per env.
  bool pending_ = false;
  Eigen::MatrixXd pending_obs_;       // (obs_dim x n_envs) raw
  Eigen::MatrixXf pending_norm_;      // (obs_dim x n_envs) what the networks saw
  Eigen::MatrixXf pending_sample_;    // (act_dim x n_envs) unclipped samples
  Eigen::MatrixXf pending_log_std_;   // (act_dim x n_envs)
  Eigen::VectorXf pending_value_;     // (n_envs)
  Eigen::VectorXf pending_log_prob_;  // (n_envs)

  Eigen::MatrixXd last_next_obs_;   // (obs_dim x n_envs) raw next_obs of each env's last stored transition
  std::vector<uint8_t> last_done_;  // (n_envs) it ended an episode: no bootstrap at the update

  uint64_t steps_ = 0;
  uint64_t updates_ = 0;
  int rollout_episodes_done_ = 0;
  float last_truncation_value_ = 0.0f;
  float last_bootstrap_value_ = 0.0f;
  Metrics metrics_;

  // Reused workspaces.
  Eigen::MatrixXf obs_col_;       // (obs_dim x 1)
  Eigen::MatrixXd action_out_;    // (act_dim x n_envs) clipped actions of actParallel
  Eigen::MatrixXf eval_col_;      // (obs_dim x 1) deterministic act(), kept apart from the pending transition
  Eigen::RowVectorXf log_prob1_;  // (1)
  // (n_envs) each: reward, value, log-prob, terminated, truncated, truncation value for RolloutBuffer::add
  std::array<Eigen::VectorXf, 6> step_vectors_;
  Eigen::VectorXf last_values_;  // (n_envs) bootstrap values at an update
  RolloutBatch batch_;
  std::vector<size_t> perm_;
  std::vector<size_t> mb_indices_;
  Eigen::VectorXf adv_;         // (M) advantages as the loss uses them
  Eigen::MatrixXf mb_log_std_;  // (act_dim x M)
  // adaptive modes: the rollout gathered whole, and the policy mean on it before the update
  std::vector<size_t> all_indices_;
  RolloutBatch move_batch_;
  Eigen::MatrixXf mean_before_;  // (act_dim x n)
  Eigen::RowVectorXf new_log_probs_;
  Eigen::RowVectorXf grad_log_probs_;
  Eigen::MatrixXf grad_mean_;   // (act_dim x M)
  Eigen::MatrixXf grad_value_;  // (1 x M)
};

}  // namespace snake_rl::rl
