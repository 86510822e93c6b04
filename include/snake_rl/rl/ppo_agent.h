// PPO (Schulman et al. 2017) for Box action spaces: a Gaussian actor with a state-independent log std and a
// separate critic, each with its own Adam; clipped surrogate, GAE(gamma, lambda), minibatch epochs, and the
// switches that make it work on MuJoCo tasks (observation and reward normalization, advantage normalization,
// gradient-norm clipping, orthogonal init, learning-rate annealing, value clipping, KL early stop). The
// policy std has six modes: learned, fixed, two per-trajectory sampled ones (uniform, normal) of the thesis, where
// only the mean is trained and every stored action keeps the std it was drawn with, and the adaptive and morph
// modes of the thesis's future work. The config is in ppo_config.h, the networks and losses in ppo_model.h.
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
#include "snake_rl/rl/ppo_config.h"
#include "snake_rl/rl/ppo_model.h"
#include "snake_rl/rl/rollout_buffer.h"

namespace snake_rl::rl
{
class PpoAgent : public Agent
{
public:
  using StdMode = PpoStdMode;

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

  // Training: one trajectory per env in a time-major rollout (n_steps / n steps of n envs), one obs and reward
  // normalizer over all of them, per-env reward-scaler returns and per-env sampled stds.
  int maxParallelEnvs() const override { return kMaxParallelEnvs; }
  /// Before the first transition only; n must divide agent.n_steps (ConfigError otherwise).
  void setParallelEnvs(int n) override;
  /// Per env a sample mean + std eps (eps from the agent's Rng; morph: a draw of the mixture), clipped to the
  /// action bounds for the env, while the unclipped sample, its log-prob and V(obs) are kept for observe().
  Eigen::MatrixXd act(const Eigen::MatrixXd& obs) override;
  /// Stores the transitions of the last act() (InvalidArgument if there is none or `step.obs` differs),
  /// updates the normalizers, bootstraps a truncation with V(next_obs), and runs the update when the rollout
  /// is complete. An interrupted column is stored as a truncation at its observation (reward 0, bootstrapped
  /// with V(obs)), so the env's trajectory ends at its last real state; it touches no normalizer.
  void observe(const ParallelStep& step) override;
  /// Sampled std modes draw the std of env `env`'s new trajectory here.
  void episodeStart(int env) override;
  /// Without explore: the mean, clipped; no random draw, no statistics touched. With it: the same kind of
  /// sample as act() (the per-trajectory std modes: training env 0's std), nothing kept.
  Eigen::MatrixXd predict(const Eigen::MatrixXd& obs, bool explore) override;
  /// The required losses and charts of the last update (see agent.h), plus "charts/updates".
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return s_.steps; }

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
  double morphWeight() const { return s_.morph_weight; }

  const PpoConfig& config() const { return config_; }
  StdMode stdMode() const { return std_mode_; }
  uint64_t updates() const { return s_.updates; }
  nn::Mlp<float>& actor() { return s_.actor; }
  const nn::Mlp<float>& actor() const { return s_.actor; }
  nn::Mlp<float>& critic() { return s_.critic; }
  const nn::Mlp<float>& critic() const { return s_.critic; }
  const nn::Adam<float>& actorOptimizer() const { return s_.actor_adam; }
  const nn::Adam<float>& criticOptimizer() const { return s_.critic_adam; }
  const RolloutBuffer& rolloutBuffer() const { return s_.buffer; }
  /// Per-sample log std of the stored actions (act_dim x buffer size), used by the sampled modes.
  Eigen::Ref<const Eigen::MatrixXf> sampleLogStd() const;
  /// The truncation value stored with the last truncated transition, and the last-step bootstrap of the
  /// last update (0 when the rollout ended an episode).
  float lastTruncationValue() const { return s_.last_truncation_value; }
  float lastBootstrapValue() const { return s_.last_bootstrap_value; }
  /// Finished episodes in the current rollout.
  int rolloutEpisodes() const { return s_.rollout_episodes_done; }
  /// Observation statistics (normalize_observations): mean, var and count.
  const Eigen::VectorXd& obsMean() const { return s_.obs_stats.mean(); }
  const Eigen::VectorXd& obsVar() const { return s_.obs_stats.var(); }
  double obsCount() const { return s_.obs_stats.count(); }

private:
  /// The actor's rows of normalized observations (obs_dim x n): all but the privileged tail, which only the
  /// critic reads. A view, no copy.
  Eigen::Block<const Eigen::MatrixXf> actorRows(const Eigen::MatrixXf& obs) const { return obs.topRows(actor_in_); }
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
  int actor_in_;  // the rows of an observation the actor reads: obs_dim minus the space's privileged tail
  int act_dim_;
  Eigen::VectorXd act_low_;   // (act_dim)
  Eigen::VectorXd act_high_;  // (act_dim)
  Eigen::VectorXf box_low_;   // (act_dim) morph mode: the uniform part's box, the action bounds in float
  Eigen::VectorXf box_high_;  // (act_dim)

  // Everything a checkpoint holds beyond the config and the sizes: one field list (visitState in the .cpp) for
  // save and load; load reads into a copy and commits it whole.
  struct State
  {
    nn::Mlp<float> actor;  // Gaussian head: mean, then act_dim log-std parameters
    nn::Mlp<float> critic;
    nn::Adam<float> actor_adam;
    nn::Adam<float> critic_adam;
    RolloutBuffer buffer;
    Eigen::MatrixXf sample_log_std;  // (act_dim x n_steps) log std each stored action was drawn with
    Rng rng;                         // action and per-trajectory std draws

    // Normalizers (SB3's VecNormalize): observations, and the discounted return the rewards are scaled by.
    RunningMeanStd obs_stats;  // (obs_dim)
    RunningMeanStd ret_stats;  // (1)

    Eigen::VectorXf traj_log_std{};  // (n_envs) sampled modes: log std of each env's current trajectory
    double morph_weight = 0.0;       // morph mode: the uniform weight, constant between updates
    Eigen::VectorXd ret{};           // (n_envs) running discounted return of the reward scaler, per env

    // The step in flight between act and observe, one column per env.
    bool pending = false;
    Eigen::MatrixXd pending_obs{};       // (obs_dim x n_envs) raw
    Eigen::MatrixXf pending_norm{};      // (obs_dim x n_envs) what the networks saw
    Eigen::MatrixXf pending_sample{};    // (act_dim x n_envs) unclipped samples
    Eigen::MatrixXf pending_log_std{};   // (act_dim x n_envs)
    Eigen::VectorXf pending_value{};     // (n_envs)
    Eigen::VectorXf pending_log_prob{};  // (n_envs)

    Eigen::MatrixXd last_next_obs{};   // (obs_dim x n_envs) raw next_obs of each env's last stored transition
    std::vector<uint8_t> last_done{};  // (n_envs) it ended an episode: no bootstrap at the update

    uint64_t steps = 0;
    uint64_t updates = 0;
    int32_t rollout_episodes_done = 0;
    float last_truncation_value = 0.0f;
    float last_bootstrap_value = 0.0f;
    Metrics metrics{};
  };
  static State initialState(const PpoConfig& config, StdMode std_mode, int obs_dim, int actor_in, int act_dim,
                            uint64_t seed);
  /// The checkpoint's field list, in order: the sizes this agent expects, then `s` (this agent's state when
  /// saving, a copy of it when loading), for StateWriter and StateReader (common/state_archive.h).
  template <typename S, typename Archive>
  void visitState(S& s, Archive& a) const;

  State s_;
  uint64_t buffer_seed_ = 0;  // the rollout buffer's shuffling stream (rebuilt by setParallelEnvs)

  // Reused workspaces.
  Eigen::MatrixXf obs_col_;       // (obs_dim x 1)
  Eigen::MatrixXd action_out_;    // (act_dim x n_envs) clipped actions of act
  Eigen::MatrixXf eval_col_;      // (obs_dim x 1) predict(), kept apart from the pending transition
  Eigen::MatrixXf eval_sample_;   // (act_dim x 1) predict(): an exploring morph draw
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
