// DDPG (Lillicrap et al. 2016, "Continuous control with deep reinforcement learning"): a deterministic tanh
// actor, a critic whose action enters at its second layer, target networks tracked by soft updates, uniform
// replay, and action-space (OU, Gaussian) or adaptive parameter-space exploration (Plappert et al. 2018).
// The thesis's continuous-control agent on Pendulum and the swimmer. The config is in ddpg_config.h, the networks
// in ddpg_model.h.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/common/running_mean_std.h"
#include "snake_rl/env/env.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/adaptive_param_noise.h"
#include "snake_rl/rl/agent.h"
#include "snake_rl/rl/ddpg_config.h"
#include "snake_rl/rl/ddpg_model.h"
#include "snake_rl/rl/noise.h"
#include "snake_rl/rl/replay_buffer.h"

namespace snake_rl
{
namespace rl
{
/// One DDPG learner. Actions are produced in [-1, 1] by the actor (plus noise, clipped) and mapped affinely
/// to the action box; the replay stores them in [-1, 1], so the critic sees the same scale for every env.
class DdpgAgent : public PerEnvAgent
{
public:
  static constexpr const char* kAlgorithm = "ddpg";

  /// Validates `config` (ConfigError). Throws InvalidArgument unless both spaces are boxes and the action box
  /// has finite bounds with low < high.
  DdpgAgent(const DdpgConfig& config, const env::Space& observation_space, const env::Space& action_space,
            uint64_t seed);
  ~DdpgAgent() override;

  std::string algorithm() const override { return kAlgorithm; }
  /// Resets OU noise and re-perturbs the parameter-noise actor (one noise process for all training envs).
  void episodeStart(int env) override;
  Metrics metrics() const override;
  uint64_t stepsObserved() const override { return s_.steps_observed; }
  /// With twin_critics and a pool of two or more threads, the two critics (their target values and their
  /// gradient steps) are computed on two threads; the numbers are the same either way.
  void setWorkerPool(WorkerPool* pool) override { pool_ = pool; }
  int usefulThreads() const override { return config_.twin_critics ? 2 : 1; }
  void save(BinaryWriter& out, const SaveOptions& options) const override;
  /// All-or-nothing: on a SerializationError the agent is left as it was.
  void load(BinaryReader& in) override;

  // ---- inspection (tests, tools) ----
  const DdpgConfig& config() const { return config_; }
  const nn::Mlp<float>& actor() const { return s_.actor; }
  const nn::Mlp<float>& critic() const { return s_.critic; }
  const nn::Mlp<float>& actorTarget() const { return s_.actor_target; }
  const nn::Mlp<float>& criticTarget() const { return s_.critic_target; }
  /// The second critic and its target (twin_critics); untrained copies of the first's shape otherwise.
  const nn::Mlp<float>& critic2() const { return s_.critic2; }
  const nn::Mlp<float>& critic2Target() const { return s_.critic2_target; }
  const nn::Mlp<float>& perturbedActor() const { return s_.perturbed_actor; }
  const ReplayBuffer& replay() const { return replay_; }
  /// The OU or Gaussian process; null for param and none.
  const ActionNoise* actionNoise() const { return action_noise_.get(); }
  /// Current parameter-noise stddev (0 unless noise is param).
  double paramNoiseStddev() const;
  /// Gradient steps taken so far.
  uint64_t updates() const { return s_.updates; }

  // ---- the update's pieces, exposed so tests can check each against hand-made data ----
  /// One gradient step on `batch` (raw observations, actions in [-1, 1]): the critic (both with
  /// twin_critics), then, on every policy_delay-th step, the actor and the soft target updates.
  /// Batch::weights are not used (uniform replay).
  void update(const Batch& batch);
  /// Critic targets y_j = reward_scale r_j + gamma (1 - terminated_j) Q'(s'_j, a'_j) (1 x B), where
  /// a'_j = clip(mu'(s'_j) + clip(eps_j, -c, c), -1, 1) with eps_j ~ N(0, target_noise^2) (a'_j = mu'(s'_j)
  /// when target_noise is 0), and Q' = min(Q'_1, Q'_2) with twin_critics. Draws the smoothing noise.
  void criticTargets(const Batch& batch, Eigen::MatrixXf& targets);
  /// The actor loss -mean_j Q(s_j, mu(s_j)) on raw observations (obs_dim x B), and (if `grad` is given) its
  /// gradient with respect to the actor's flat parameters, exactly as update() computes it. Parameters and
  /// the actor's accumulated gradients are left unchanged.
  double actorLoss(const Eigen::MatrixXf& obs, Eigen::VectorXf* grad = nullptr);
  /// The actor's parameters, writable (finite-difference checks).
  nn::VectorMap<float> actorParams() { return s_.actor.params(); }
  /// One parameter-noise adaptation on a replay batch (what observe() does every param_noise_adapt_every
  /// steps): perturbs a scratch copy of the actor with the current stddev, measures the action-space distance
  /// to the actor and adapts. Returns the distance. Throws InvalidArgument unless noise is param and the
  /// replay holds at least one transition.
  double adaptParamNoise();

protected:
  /// explore: uniform random for the first random_steps observed steps, then the actor (the perturbed one
  /// with parameter noise) plus action noise, clipped; an exploring evaluation draws the same way. Otherwise
  /// the actor's action: no draws, no statistics.
  void actOne(const Column& obs, bool explore, bool training, ColumnOut action) override;
  /// Stores the transition, updates the normalizer and parameter noise when due, and trains when due.
  void observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs, bool terminated,
                  bool truncated) override;

private:
  void buildNetworks(Rng& init_rng);
  void perturbActor();
  // Writes the normalized observations of `raw` (obs_dim x B) into `out` (identity when normalization is off).
  void normalizeInto(const Eigen::Ref<const Eigen::MatrixXf>& raw, Eigen::MatrixXf& out) const;
  void refreshNormalizer();
  // fn(0) for the critic and, with twin critics, fn(1) for the second: on two threads of the pool if it has them.
  void forEachCritic(const std::function<void(size_t)>& fn);
  std::unique_ptr<ActionNoise> makeActionNoise(uint64_t seed) const;

  DdpgConfig config_;
  int obs_dim_;
  int act_dim_;
  Eigen::VectorXd action_low_;     // (act_dim)
  Eigen::VectorXd action_center_;  // (act_dim) (high + low) / 2
  Eigen::VectorXd action_scale_;   // (act_dim) (high - low) / 2
  nn::Activation activation_;
  bool use_param_noise_ = false;  // noise == "param", decided once

  // Everything a checkpoint holds but the action noise and the replay buffer: one field list (visitState) for
  // save and load; load reads into a copy and commits it once the replay buffer has loaded too.
  struct State
  {
    nn::Mlp<float> actor;   // obs -> [-1, 1]^act_dim
    nn::Mlp<float> critic;  // (obs; action at layer 1) -> Q
    nn::Mlp<float> actor_target;
    nn::Mlp<float> critic_target;
    nn::Mlp<float> critic2;  // twin_critics: the second critic (trained, never acts)
    nn::Mlp<float> critic2_target;
    nn::Mlp<float> perturbed_actor;  // parameter noise: acts while exploring
    nn::Adam<float> actor_adam;
    nn::Adam<float> critic_adam;
    nn::Adam<float> critic2_adam;
    AdaptiveParamNoise param_noise;  // used when noise == param
    RunningMeanStd obs_rms;
    Rng rng;         // random actions of the warm-up phase
    Rng target_rng;  // target policy smoothing noise

    uint64_t steps_observed = 0;
    uint64_t updates = 0;
    uint64_t adaptations = 0;
    // latest metrics
    double q_loss = 0.0;
    double actor_loss = 0.0;
    double q_values = 0.0;
    // The last actor step's batch: mean |a|, the share of |a| > 0.99 (tanh saturation), the largest |mean a_i|
    // over the joints (a bias, such as one that turns a swimmer in circles) and mean |dQ/da|.
    // Checkpointed (format 3) so a resumed run reports what the original would; NaN (not reported) before the
    // first actor step and after loading an older format.
    double action_abs_mean = std::numeric_limits<double>::quiet_NaN();
    double action_saturation = std::numeric_limits<double>::quiet_NaN();
    double action_bias = std::numeric_limits<double>::quiet_NaN();
    double dq_da_abs_mean = std::numeric_limits<double>::quiet_NaN();
    double q2_loss = 0.0;
    double param_noise_distance = 0.0;
  };
  static State initialState(const DdpgConfig& config, int obs_dim, int act_dim, nn::Activation activation,
                            uint64_t seed);
  /// The checkpoint's field list, in order: the sizes and modes this agent expects, then `s` and the action
  /// noise (this agent's when saving, copies when loading), for StateWriter and StateReader
  /// (common/state_archive.h).
  template <typename S, typename Noise, typename Archive>
  void visitState(S& s, Noise* noise, Archive& a) const;

  State s_;
  nn::Mlp<float> adaptive_actor_;  // parameter noise: scratch copy for measuring the distance (not state)
  ReplayBuffer replay_;
  std::unique_ptr<ActionNoise> action_noise_;  // ou / gaussian
  WorkerPool* pool_ = nullptr;                 // the trainer's, for the twin critics (not owned, not state)

  // ---- workspaces, sized once and reused (no allocation per step after warm-up) ----
  Eigen::VectorXf norm_mean_;     // (obs_dim) float copy of the normalizer's mean
  Eigen::VectorXf norm_inv_std_;  // (obs_dim) 1 / sqrt(var + 1e-8)
  Batch batch_;
  Eigen::MatrixXf obs_n_;         // (obs_dim x B)
  Eigen::MatrixXf next_obs_n_;    // (obs_dim x B)
  Eigen::MatrixXf targets_;       // (1 x B)
  Eigen::MatrixXf next_actions_;  // (act_dim x B) the target actions a'
  Eigen::MatrixXf q_next_;        // (1 x B) the target critics' value of (s', a')
  Eigen::MatrixXf q_next2_;       // (1 x B) the second target critic's, when computed on another thread
  Eigen::MatrixXf q_grad2_;       // (1 x B) the second critic's loss gradient
  Eigen::MatrixXf q_grad_;        // (1 x B)
  Eigen::MatrixXf dq_da_;         // (act_dim x B)
  Eigen::MatrixXf actions_a_;     // (act_dim x B) param-noise distance: the actor's actions
  Eigen::MatrixXf obs1_;          // (obs_dim x 1) acting
  Eigen::MatrixXf obs1_n_;        // (obs_dim x 1)
  Eigen::VectorXf obs_f_;         // (obs_dim) observe(): float copies
  Eigen::VectorXf next_obs_f_;    // (obs_dim)
  Eigen::VectorXf action_f_;      // (act_dim) in [-1, 1]
  Eigen::VectorXf saved_grads_;   // actorLoss(): the actor's gradients, restored afterwards
};

}  // namespace rl
}  // namespace snake_rl
