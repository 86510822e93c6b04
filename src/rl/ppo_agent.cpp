// PPO: sampling with the std modes, the in-agent normalizers, rollout collection with
// exact truncation bootstraps, the minibatch update (clipped surrogate, value loss, entropy) and bit-exact
// checkpoints.
#include "snake_rl/rl/ppo_agent.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <utility>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/nn/gaussian_head.h"
#include "snake_rl/nn/normal_uniform_mixture.h"
#include "snake_rl/nn/parameters.h"

namespace snake_rl::rl
{
namespace
{
constexpr char kTag[] = "ppo";
constexpr uint32_t kVersion = 3;                        // 2: parallel envs; 3: the morph weight
constexpr double kNormEpsilon = 1e-8;                   // VecNormalize's epsilon under the square root
constexpr double kAdvantageEpsilon = 1e-8;              // SB3's advantage normalization epsilon
constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 log(2 pi)
constexpr double kStatsPrior = 1e-4;                    // RunningMeanStd's pseudo-count

bool sampledMode(PpoStdMode mode)
{
  return mode == PpoStdMode::Uniform || mode == PpoStdMode::Normal;
}

using Mixture = nn::NormalUniformMixture<float>;

bool morphAdaptive(const PpoConfig& c)
{
  return c.morph_drive == "adaptive";
}

// The modes that measure how far each update moved the policy mean.
bool measuresMove(PpoStdMode mode, const PpoConfig& c)
{
  return mode == PpoStdMode::Adaptive || (mode == PpoStdMode::Morph && morphAdaptive(c));
}

const PpoConfig& validated(const PpoConfig& c)
{
  c.validate();
  return c;
}

int checkedObsDim(const env::Space& observation_space)
{
  if (observation_space.isDiscrete() || observation_space.dim() <= 0)
    throw InvalidArgument("PpoAgent: the observation space must be a non-empty Box");
  return observation_space.dim();
}

int checkedActDim(const env::Space& action_space)
{
  if (action_space.isDiscrete())
    throw InvalidArgument("PpoAgent: the action space must be a Box (a Gaussian policy), got Discrete(" +
                          std::to_string(action_space.n) + ")");
  if (action_space.dim() <= 0)
    throw InvalidArgument("PpoAgent: the action space has no dimensions");
  return action_space.dim();
}

// One stream per consumer (actor init, critic init, minibatch shuffling, action draws), common/random.h.
uint64_t streamSeed(uint64_t seed, uint64_t stream)
{
  constexpr uint32_t kPpoDomain = 0x70706fU;  // "ppo"
  return snake_rl::streamSeed(seed, stream, kPpoDomain);
}

/// Population variance of a vector, in double.
double variance(const Eigen::Ref<const Eigen::VectorXf>& x)
{
  if (x.size() == 0)
    return 0.0;
  const Eigen::ArrayXd d = x.cast<double>().array();
  return (d - d.mean()).square().mean();
}

// The actor's log-std parameters at construction: the learned mode's init, else the std the mode starts from.
double initialLogStd(const PpoConfig& c, PpoStdMode mode)
{
  if (mode == PpoStdMode::Fixed || mode == PpoStdMode::Adaptive)
    return std::log(c.fixed_std);
  if (mode == PpoStdMode::Morph)
    return std::log(c.morph_std);
  return c.log_std_init;
}

}  // namespace

// ---- construction ----

PpoAgent::PpoAgent(const PpoConfig& config, const env::Space& observation_space, const env::Space& action_space,
                   uint64_t seed)
  : config_(validated(config)),
    std_mode_(ppoStdMode(config_.std_mode)),
    obs_dim_(checkedObsDim(observation_space)),
    act_dim_(checkedActDim(action_space)),
    act_low_(action_space.low),
    act_high_(action_space.high),
    actor_(makePpoNetwork(ppoNetwork(config_, config_.actor_hidden_sizes, obs_dim_, act_dim_, nn::Head::Gaussian),
                          ppoInit(config_, 0.01, initialLogStd(config_, std_mode_)), streamSeed(seed, 0))),
    critic_(makePpoNetwork(ppoNetwork(config_, config_.critic_hidden_sizes, obs_dim_, 1, nn::Head::Plain),
                           ppoInit(config_, 1.0, 0.0), streamSeed(seed, 1))),
    actor_adam_(actor_.numParams(), nn::AdamConfig{config_.lr_actor, 0.9, 0.999, config_.adam_epsilon}),
    critic_adam_(critic_.numParams(), nn::AdamConfig{config_.lr_critic, 0.9, 0.999, config_.adam_epsilon}),
    buffer_(static_cast<size_t>(config_.n_steps), obs_dim_, act_dim_, streamSeed(seed, 2)),
    sample_log_std_(Eigen::MatrixXf::Zero(act_dim_, config_.n_steps)),
    rng_(streamSeed(seed, 3)),
    obs_stats_(obs_dim_, kStatsPrior),
    ret_stats_(1, kStatsPrior),
    buffer_seed_(streamSeed(seed, 2))
{
  if (action_space.low.size() != act_dim_ || action_space.high.size() != act_dim_)
    throw InvalidArgument("PpoAgent: the action space's bounds do not match its dimension");
  if (std_mode_ == StdMode::Morph)
  {
    for (int i = 0; i < act_dim_; ++i)
      if (!(std::isfinite(act_low_[i]) && std::isfinite(act_high_[i]) && act_low_[i] < act_high_[i]))
        detail::badKey("std_mode", "morph needs a bounded action space (its uniform part spans the box); action " +
                                       std::to_string(i) + " spans [" + detail::num(act_low_[i]) + ", " +
                                       detail::num(act_high_[i]) + "]");
    box_low_ = act_low_.cast<float>();
    box_high_ = act_high_.cast<float>();
    morph_weight_ = config_.morph_weight_init;
  }
  resizeEnvState();
  obs_col_.setZero(obs_dim_, 1);
  eval_col_.setZero(obs_dim_, 1);
  log_prob1_.setZero(1);
  perm_.reserve(static_cast<size_t>(config_.n_steps));
  mb_indices_.reserve(static_cast<size_t>(config_.minibatch_size));
}

void PpoAgent::resizeEnvState()
{
  const int n = parallel_envs_;
  // Until an env's first episode start a sampled mode explores with the centre of its distribution.
  float centre = 0.0f;
  if (std_mode_ == StdMode::Uniform)
    centre = static_cast<float>(std::log(0.5 * (config_.uniform_std_low + config_.uniform_std_high)));
  else if (std_mode_ == StdMode::Normal)
    centre = static_cast<float>(std::log(std::max(config_.normal_std_mean, config_.normal_std_min)));
  traj_log_std_.setConstant(n, centre);
  ret_.setZero(n);
  pending_obs_.setZero(obs_dim_, n);
  pending_norm_.setZero(obs_dim_, n);
  pending_sample_.setZero(act_dim_, n);
  pending_log_std_.setZero(act_dim_, n);
  pending_value_.setZero(n);
  pending_log_prob_.setZero(n);
  last_next_obs_.setZero(obs_dim_, n);
  last_done_.assign(static_cast<size_t>(n), 1);
  for (auto& v : step_vectors_)
    v.setZero(n);
  last_values_.setZero(n);
  action_out_.setZero(act_dim_, n);
}

void PpoAgent::setParallelEnvs(int n)
{
  if (n == parallel_envs_)
    return;
  if (pending_ || steps_ > 0 || buffer_.steps() > 0)
    throw ConfigError("trainer.num_envs: the ppo agent's number of envs is fixed once it has seen a transition");
  if (n >= 1 && config_.n_steps % n != 0)
    detail::badKey("n_steps", "must be a multiple of trainer.num_envs (" + std::to_string(n) + "), got " +
                                  std::to_string(config_.n_steps));
  Agent::setParallelEnvs(n);
  buffer_ =
      RolloutBuffer(static_cast<size_t>(config_.n_steps / n), obs_dim_, act_dim_, buffer_seed_, static_cast<size_t>(n));
  resizeEnvState();
}

// ---- acting ----

void PpoAgent::normalizeInto(const Eigen::VectorXd& obs, Eigen::MatrixXf& out) const
{
  out.resize(obs_dim_, 1);
  normalizeColumn(obs, out.col(0));
}

void PpoAgent::normalizeColumn(const Eigen::Ref<const Eigen::VectorXd>& obs, Eigen::Ref<Eigen::VectorXf> out) const
{
  if (!config_.normalize_observations)
  {
    out = obs.cast<float>();
    return;
  }
  for (int i = 0; i < obs_dim_; ++i)
  {
    const double z = (obs[i] - obs_stats_.mean()[i]) / std::sqrt(obs_stats_.var()[i] + kNormEpsilon);
    out(i) = static_cast<float>(std::clamp(z, -config_.obs_clip, config_.obs_clip));
  }
}

void PpoAgent::updateObsStats(const Eigen::Ref<const Eigen::VectorXd>& obs)
{
  obs_stats_.update(obs);
}

float PpoAgent::scaleReward(int env, double reward, bool done)
{
  // VecNormalize(norm_reward): divide by the std of the running discounted return (one per env, one shared
  // statistic), which resets at episode ends.
  double& ret = ret_[env];
  ret = ret * config_.gamma + reward;
  ret_stats_.update(Eigen::Map<const Eigen::VectorXd>(&ret, 1));
  const double scaled =
      std::clamp(reward / std::sqrt(ret_stats_.var()[0] + kNormEpsilon), -config_.reward_clip, config_.reward_clip);
  if (done)
    ret = 0.0;
  return static_cast<float>(scaled);
}

double PpoAgent::criticValue(const Eigen::MatrixXf& obs_col)
{
  return static_cast<double>(critic_.forward(obs_col)(0, 0));
}

Eigen::VectorXd PpoAgent::act(const Eigen::VectorXd& obs, bool explore)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("PpoAgent::act: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  if (!obs.allFinite())
    throw InvalidArgument("PpoAgent::act: observation is not finite");
  Eigen::VectorXd action(act_dim_);
  if (!explore)
  {
    normalizeInto(obs, eval_col_);
    const auto mean = actor_.forward(eval_col_);
    for (int i = 0; i < act_dim_; ++i)
      action[i] = std::clamp(static_cast<double>(mean(i, 0)), act_low_[i], act_high_[i]);
    return action;
  }
  if (parallel_envs_ != 1)
  {
    // Not one of the training envs (they act through actParallel): an exploring evaluation. A sample of the
    // current policy (the per-trajectory std modes: training env 0's std), clipped; the training envs' pending
    // state is left alone.
    normalizeInto(obs, eval_col_);
    const auto mean = actor_.forward(eval_col_);
    if (std_mode_ == StdMode::Morph)
    {
      Eigen::MatrixXf sample;
      Mixture::sample(mean, actor_.gaussianHead().logStd(), static_cast<float>(morph_weight_), box_low_, box_high_,
                      rng_, sample);
      for (int i = 0; i < act_dim_; ++i)
        action[i] = std::clamp(static_cast<double>(sample(i, 0)), act_low_[i], act_high_[i]);
      return action;
    }
    for (int i = 0; i < act_dim_; ++i)
    {
      const float log_std = sampledMode(std_mode_) ? traj_log_std_[0] : actor_.gaussianHead().logStd()(i);
      const double sample = static_cast<double>(mean(i, 0) + std::exp(log_std) * static_cast<float>(normal(rng_)));
      action[i] = std::clamp(sample, act_low_[i], act_high_[i]);
    }
    return action;
  }
  pending_obs_.col(0) = obs;
  actPending();
  action = action_out_.col(0);
  return action;
}

Eigen::MatrixXd PpoAgent::actParallel(const Eigen::MatrixXd& obs)
{
  if (obs.rows() != obs_dim_ || obs.cols() != parallel_envs_)
    throw ShapeError("PpoAgent::actParallel: observations are " + std::to_string(obs.rows()) + "x" +
                     std::to_string(obs.cols()) + ", expected " + std::to_string(obs_dim_) + "x" +
                     std::to_string(parallel_envs_));
  if (!obs.allFinite())
    throw InvalidArgument("PpoAgent::actParallel: an observation is not finite");
  pending_obs_ = obs;
  actPending();
  return action_out_;
}

void PpoAgent::actPending()
{
  const int n = parallel_envs_;
  for (int e = 0; e < n; ++e)
  {
    normalizeColumn(pending_obs_.col(e), pending_norm_.col(e));
    if (sampledMode(std_mode_))
      pending_log_std_.col(e).setConstant(traj_log_std_[e]);
    else
      pending_log_std_.col(e) = actor_.gaussianHead().logStd();
  }
  const auto mean = actor_.forward(pending_norm_);
  if (std_mode_ == StdMode::Morph)
  {
    const auto w = static_cast<float>(morph_weight_);
    Mixture::sample(mean, pending_log_std_, w, box_low_, box_high_, rng_, pending_sample_);
    Mixture::logProb(mean, pending_log_std_, w, box_low_, box_high_, pending_sample_, log_prob1_);
  }
  else
  {
    // The same draws as GaussianHead::sample, with the std of the current mode; env by env.
    for (int e = 0; e < n; ++e)
      for (int i = 0; i < act_dim_; ++i)
        pending_sample_(i, e) = mean(i, e) + std::exp(pending_log_std_(i, e)) * static_cast<float>(normal(rng_));
    nn::GaussianHead<float>::logProb(mean, pending_log_std_, pending_sample_, log_prob1_);
  }
  pending_log_prob_ = log_prob1_.transpose();
  pending_value_ = critic_.forward(pending_norm_).row(0).transpose();
  pending_ = true;
  for (int e = 0; e < n; ++e)
    for (int i = 0; i < act_dim_; ++i)
      action_out_(i, e) = std::clamp(static_cast<double>(pending_sample_(i, e)), act_low_[i], act_high_[i]);
}

void PpoAgent::episodeStart()
{
  sampleTrajectoryStd(0);
}

void PpoAgent::envEpisodeStart(int env)
{
  if (env < 0 || env >= parallel_envs_)
    throw InvalidArgument("PpoAgent::envEpisodeStart: env " + std::to_string(env) + " of " +
                          std::to_string(parallel_envs_));
  sampleTrajectoryStd(env);
}

void PpoAgent::sampleTrajectoryStd(int env)
{
  if (std_mode_ == StdMode::Uniform)
  {
    traj_log_std_[env] = static_cast<float>(std::log(uniform(rng_, config_.uniform_std_low, config_.uniform_std_high)));
  }
  else if (std_mode_ == StdMode::Normal)
  {
    const double s = normal(rng_, config_.normal_std_mean, config_.normal_std_stddev);
    traj_log_std_[env] = static_cast<float>(std::log(std::max(s, config_.normal_std_min)));
  }
}

void PpoAgent::observe(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
                       const Eigen::VectorXd& next_obs, bool terminated, bool truncated)
{
  if (parallel_envs_ != 1)
    throw InvalidArgument("PpoAgent::observe: the agent runs " + std::to_string(parallel_envs_) +
                          " envs; use observeParallel");
  if (!pending_)
    throw InvalidArgument("PpoAgent::observe: no act(obs, explore=true) preceded this transition");
  if (obs.size() != obs_dim_ || obs != pending_obs_.col(0))
    throw InvalidArgument("PpoAgent::observe: obs is not the observation of the last act(obs, explore=true)");
  if (action.size() != act_dim_)
    throw ShapeError("PpoAgent::observe: action has " + std::to_string(action.size()) + " entries, expected " +
                     std::to_string(act_dim_));
  if (next_obs.size() != obs_dim_)
    throw ShapeError("PpoAgent::observe: next_obs has " + std::to_string(next_obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  if (!next_obs.allFinite())
    throw InvalidArgument("PpoAgent::observe: next_obs is not finite");
  if (!std::isfinite(reward))
    throw InvalidArgument("PpoAgent::observe: reward is not finite");
  recordEnv(0, reward, next_obs, terminated, truncated, false);
  commitStep();
}

void PpoAgent::observeParallel(const ParallelStep& step)
{
  const int n = parallel_envs_;
  if (!pending_)
    throw InvalidArgument("PpoAgent::observeParallel: no actParallel preceded this step");
  if (step.obs.rows() != obs_dim_ || step.obs.cols() != n || step.obs != pending_obs_)
    throw InvalidArgument("PpoAgent::observeParallel: obs are not the observations of the last actParallel");
  if (step.actions.rows() != act_dim_ || step.actions.cols() != n || step.rewards.size() != n ||
      step.next_obs.rows() != obs_dim_ || step.next_obs.cols() != n || static_cast<int>(step.terminated.size()) != n ||
      static_cast<int>(step.truncated.size()) != n || static_cast<int>(step.interrupted.size()) != n)
    throw ShapeError("PpoAgent::observeParallel: the step's shapes do not match " + std::to_string(n) + " envs");
  for (int e = 0; e < n; ++e)
  {
    if (step.interrupted[static_cast<size_t>(e)])
      continue;
    if (!step.next_obs.col(e).allFinite() || !std::isfinite(step.rewards[e]))
      throw InvalidArgument("PpoAgent::observeParallel: env " + std::to_string(e) +
                            "'s next_obs or reward is not finite");
  }
  for (int e = 0; e < n; ++e)
    recordEnv(e, step.rewards[e], step.next_obs.col(e), step.terminated[static_cast<size_t>(e)] != 0,
              step.truncated[static_cast<size_t>(e)] != 0, step.interrupted[static_cast<size_t>(e)] != 0);
  commitStep();
}

void PpoAgent::recordEnv(int env, double reward, const Eigen::Ref<const Eigen::VectorXd>& next_obs, bool terminated,
                         bool truncated, bool interrupted)
{
  float r = 0.0f;
  float truncation_value = 0.0f;
  if (interrupted)
  {
    // The env broke: end its trajectory at the last real state, worth what the critic says it is.
    terminated = false;
    truncated = true;
    truncation_value = pending_value_[env];
    ret_[env] = 0.0;
    last_next_obs_.col(env) = pending_obs_.col(env);
  }
  else
  {
    const bool done = terminated || truncated;
    if (config_.normalize_observations)
      updateObsStats(pending_obs_.col(env));
    r = config_.normalize_reward ? scaleReward(env, reward, done) : static_cast<float>(reward);
    if (truncated && !terminated)
    {
      // The cut episode's future still counts: bootstrap with V of its final observation.
      normalizeColumn(next_obs, obs_col_.col(0));
      truncation_value = static_cast<float>(criticValue(obs_col_));
      last_truncation_value_ = truncation_value;
    }
    last_next_obs_.col(env) = next_obs;
    ++steps_;
    if (done)
      ++rollout_episodes_done_;
  }
  step_vectors_[0][env] = r;
  step_vectors_[1][env] = pending_value_[env];
  step_vectors_[2][env] = pending_log_prob_[env];
  step_vectors_[3][env] = terminated ? 1.0f : 0.0f;
  step_vectors_[4][env] = truncated ? 1.0f : 0.0f;
  step_vectors_[5][env] = truncation_value;
  last_done_[static_cast<size_t>(env)] = (terminated || truncated) ? 1 : 0;
}

void PpoAgent::commitStep()
{
  pending_ = false;
  // The unclipped samples are stored: their log-probs are what the ratio compares against.
  buffer_.add(pending_norm_, pending_sample_, step_vectors_[0], step_vectors_[1], step_vectors_[2], step_vectors_[3],
              step_vectors_[4], step_vectors_[5]);
  const auto n = static_cast<Eigen::Index>(parallel_envs_);
  sample_log_std_.middleCols((static_cast<Eigen::Index>(buffer_.steps()) - 1) * n, n) = pending_log_std_;
  if (buffer_.full() || (config_.rollout_episodes > 0 && rollout_episodes_done_ >= config_.rollout_episodes))
    update();
}

// ---- update ----

void PpoAgent::applyLearningRate()
{
  double frac = 1.0;
  if (config_.anneal_lr)
    frac = std::max(0.0, 1.0 - static_cast<double>(steps_) / static_cast<double>(config_.anneal_steps));
  actor_adam_.setLearningRate(config_.lr_actor * frac);
  critic_adam_.setLearningRate(config_.lr_critic * frac);
}

PpoAgent::PolicyLossStats PpoAgent::policyLoss(const RolloutBatch& batch, bool backward)
{
  const auto m = static_cast<Eigen::Index>(batch.size());
  if (batch.obs.rows() != obs_dim_ || batch.obs.cols() != m || batch.actions.rows() != act_dim_ ||
      batch.actions.cols() != m || batch.old_log_probs.size() != m || batch.advantages.size() != m)
    throw ShapeError("PpoAgent::policyLoss: batch shapes do not match its " + std::to_string(m) + " indices");
  adv_ = batch.advantages;
  if (config_.normalize_advantage && m > 1)
  {
    const double mean = adv_.cast<double>().mean();
    // Unbiased std, as torch.std in SB3 and CleanRL.
    const double var = (adv_.cast<double>().array() - mean).square().sum() / static_cast<double>(m - 1);
    const double scale = 1.0 / (std::sqrt(var) + kAdvantageEpsilon);
    for (Eigen::Index j = 0; j < m; ++j)
      adv_(j) = static_cast<float>((adv_(j) - mean) * scale);
  }

  const auto mean = actor_.forward(batch.obs);
  if (sampledMode(std_mode_))
  {
    mb_log_std_.resize(act_dim_, m);
    for (Eigen::Index j = 0; j < m; ++j)
    {
      const size_t k = batch.indices[static_cast<size_t>(j)];
      if (k >= static_cast<size_t>(sample_log_std_.cols()))
        throw InvalidArgument("PpoAgent::policyLoss: sample index " + std::to_string(k) + " out of range");
      mb_log_std_.col(j) = sample_log_std_.col(static_cast<Eigen::Index>(k));
    }
  }
  else
  {
    mb_log_std_ = actor_.gaussianHead().logStd();
  }
  const auto w = static_cast<float>(morph_weight_);
  if (std_mode_ == StdMode::Morph)
    Mixture::logProb(mean, mb_log_std_, w, box_low_, box_high_, batch.actions, new_log_probs_);
  else
    nn::GaussianHead<float>::logProb(mean, mb_log_std_, batch.actions, new_log_probs_);

  PolicyLossStats stats;
  stats.surrogate = clippedSurrogate(new_log_probs_, batch.old_log_probs, adv_, static_cast<float>(config_.clip_range),
                                     grad_log_probs_);
  const double per_sample_const = static_cast<double>(act_dim_) * (0.5 + kHalfLog2Pi);
  if (sampledMode(std_mode_))
    stats.entropy = static_cast<double>(mb_log_std_.cast<double>().sum()) / static_cast<double>(m) + per_sample_const;
  else if (std_mode_ == StdMode::Morph)
    // The mixture's entropy has no closed form: the Monte Carlo estimate -E[log p] over the batch's actions
    // (drawn from the policy before this update).
    stats.entropy = -static_cast<double>(new_log_probs_.cast<double>().mean());
  else
    stats.entropy = static_cast<double>(actor_.gaussianHead().entropy());
  // Only the learned std depends on the parameters; the other modes' entropy is a constant.
  stats.total = stats.surrogate.loss - (std_mode_ == StdMode::Learned ? config_.ent_coef * stats.entropy : 0.0);

  if (backward)
  {
    actor_.zeroGrad();
    if (std_mode_ == StdMode::Learned)
    {
      actor_.gaussianHead().logProbBackward(mean, batch.actions, grad_log_probs_, grad_mean_);
      actor_.gaussianHead().entropyBackward(static_cast<float>(-config_.ent_coef));
    }
    else if (std_mode_ == StdMode::Morph)
    {
      Mixture::logProbBackward(mean, mb_log_std_, w, box_low_, box_high_, batch.actions, grad_log_probs_,
                               {&grad_mean_, nullptr, nullptr});
    }
    else
    {
      // Nothing reaches the log-std parameters: only the mean is trained.
      nn::GaussianHead<float>::logProbGradMean(mean, mb_log_std_, batch.actions, grad_log_probs_, grad_mean_);
    }
    actor_.backward(grad_mean_, nn::Grads::Params);
  }
  return stats;
}

double PpoAgent::valueLoss(const RolloutBatch& batch, bool backward)
{
  const auto m = static_cast<Eigen::Index>(batch.size());
  const auto v = critic_.forward(batch.obs);
  grad_value_.resize(1, m);
  const double c = config_.clip_range_vf;
  const double inv_m = 1.0 / static_cast<double>(m);
  double sum = 0.0;
  for (Eigen::Index j = 0; j < m; ++j)
  {
    const double ret = batch.returns(j);
    const double d = static_cast<double>(v(0, j)) - ret;
    double sq = d * d;
    double grad = 2.0 * d * inv_m;
    if (c > 0.0)
    {
      // baselines' clipped value loss: the larger of the plain and the clipped error. When the clipped one is
      // larger the prediction lies outside the clip range and the clipped term is constant there.
      const double old = batch.old_values(j);
      const double dc = old + std::clamp(static_cast<double>(v(0, j)) - old, -c, c) - ret;
      if (dc * dc > sq)
      {
        sq = dc * dc;
        grad = 0.0;
      }
    }
    sum += sq;
    grad_value_(0, j) = static_cast<float>(grad);
  }
  if (backward)
  {
    critic_.zeroGrad();
    critic_.backward(grad_value_, nn::Grads::Params);
  }
  return sum * inv_m;
}

void PpoAgent::update()
{
  if (buffer_.steps() == 0)
    return;
  for (int e = 0; e < parallel_envs_; ++e)
  {
    last_values_[e] = 0.0f;
    if (!last_done_[static_cast<size_t>(e)])
    {
      normalizeColumn(last_next_obs_.col(e), obs_col_.col(0));
      last_values_[e] = static_cast<float>(criticValue(obs_col_));
    }
  }
  last_bootstrap_value_ = last_values_[0];
  buffer_.computeReturnsAndAdvantage(last_values_, config_.gamma, config_.gae_lambda);
  applyLearningRate();

  const size_t n = buffer_.size();
  const size_t mb = std::min(static_cast<size_t>(config_.minibatch_size), n);
  if (measuresMove(std_mode_, config_))
  {
    // The policy mean on the whole rollout before the update, to measure how far the update moves it.
    all_indices_.resize(n);
    for (size_t k = 0; k < n; ++k)
      all_indices_[k] = k;
    buffer_.getBatch(all_indices_, move_batch_);
    mean_before_ = actor_.forward(move_batch_.obs);
  }
  double policy_sum = 0.0;
  double value_sum = 0.0;
  double entropy_sum = 0.0;
  double kl_sum = 0.0;
  double clip_sum = 0.0;
  size_t batches = 0;
  size_t value_batches = 0;
  bool stop = false;
  for (int epoch = 0; epoch < config_.n_epochs && !stop; ++epoch)
  {
    buffer_.permutation(perm_);
    for (size_t start = 0; start < n; start += mb)
    {
      const size_t end = std::min(start + mb, n);
      mb_indices_.assign(perm_.begin() + static_cast<std::ptrdiff_t>(start),
                         perm_.begin() + static_cast<std::ptrdiff_t>(end));
      buffer_.getBatch(mb_indices_, batch_);

      const PolicyLossStats p = policyLoss(batch_, true);
      kl_sum += p.surrogate.approx_kl;
      ++batches;
      policy_sum += p.surrogate.loss;
      entropy_sum += p.entropy;
      clip_sum += p.surrogate.clip_fraction;
      // SB3's early stop: this minibatch's step is skipped as well.
      if (config_.target_kl > 0.0 && p.surrogate.approx_kl > 1.5 * config_.target_kl)
      {
        stop = true;
        break;
      }
      if (config_.max_grad_norm > 0.0)
        nn::clipGradNorm(actor_.grads(), static_cast<float>(config_.max_grad_norm));
      actor_adam_.step(actor_);

      value_sum += valueLoss(batch_, true);
      ++value_batches;
      if (config_.max_grad_norm > 0.0)
        nn::clipGradNorm(critic_.grads(), static_cast<float>(config_.max_grad_norm));
      critic_adam_.step(critic_);
    }
  }

  if (std_mode_ == StdMode::Adaptive)
    adaptStd(policyMove());
  if (std_mode_ == StdMode::Morph)
    driveMorph(measuresMove(std_mode_, config_) ? policyMove() : 0.0);

  const double var_returns = variance(buffer_.returns());
  const double explained = var_returns == 0.0 ? std::numeric_limits<double>::quiet_NaN()
                                              : 1.0 - variance(buffer_.returns() - buffer_.values()) / var_returns;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto mean_of = [&](double sum, size_t count) { return count ? sum / static_cast<double>(count) : nan; };
  metrics_["losses/policy_loss"] = mean_of(policy_sum, batches);
  metrics_["losses/value_loss"] = mean_of(value_sum, value_batches);
  metrics_["losses/entropy"] = mean_of(entropy_sum, batches);
  metrics_["losses/approx_kl"] = mean_of(kl_sum, batches);
  metrics_["losses/clip_fraction"] = mean_of(clip_sum, batches);
  metrics_["losses/explained_variance"] = explained;
  metrics_["charts/learning_rate"] = actor_adam_.learningRate();
  metrics_["charts/learning_rate_critic"] = critic_adam_.learningRate();
  metrics_["charts/std"] = stdSummary();
  if (std_mode_ == StdMode::Morph)
    metrics_["charts/morph_weight"] = morph_weight_;
  metrics_["charts/updates"] = static_cast<double>(updates_ + 1);
  metrics_["charts/rollout_steps"] = static_cast<double>(n);

  buffer_.reset();
  rollout_episodes_done_ = 0;
  ++updates_;
}

double PpoAgent::policyMove()
{
  const auto after = actor_.forward(move_batch_.obs);
  const double move = std::sqrt((after.cast<double>() - mean_before_.cast<double>()).array().square().mean());
  metrics_["charts/policy_move"] = move;
  return move;
}

void PpoAgent::driveMorph(double move)
{
  if (morphAdaptive(config_))
  {
    // The rule of adaptStd on the odds w / (1 - w), so that w approaches neither 0 nor 1 in a fixed step.
    const double log_odds = std::log(morph_weight_) - std::log1p(-morph_weight_);
    const double step = std::log(config_.morph_rate) * (move < config_.morph_move_target ? 1.0 : -1.0);
    const double w = 1.0 / (1.0 + std::exp(-(log_odds + step)));
    morph_weight_ = std::clamp(w, config_.morph_weight_min, config_.morph_weight_max);
  }
  else
  {
    const double frac = std::min(1.0, static_cast<double>(steps_) / static_cast<double>(config_.anneal_steps));
    morph_weight_ = config_.morph_weight_init + (config_.morph_weight_final - config_.morph_weight_init) * frac;
  }
}

void PpoAgent::adaptStd(double move)
{
  const double factor =
      move < config_.adaptive_move_target ? config_.adaptive_std_rate : 1.0 / config_.adaptive_std_rate;
  auto log_std = actor_.gaussianHead().logStd();
  const double lo = std::log(config_.adaptive_std_min);
  const double hi = std::log(config_.adaptive_std_max);
  for (Eigen::Index i = 0; i < log_std.size(); ++i)
    log_std(i) = static_cast<float>(std::clamp(static_cast<double>(log_std(i)) + std::log(factor), lo, hi));
}

double PpoAgent::stdSummary() const
{
  if (sampledMode(std_mode_))
  {
    const auto n = static_cast<Eigen::Index>(buffer_.size());
    if (n == 0)
      return traj_log_std_.cast<double>().array().exp().mean();
    return sample_log_std_.leftCols(n).cast<double>().array().exp().mean();
  }
  return currentStd().mean();
}

Metrics PpoAgent::metrics() const
{
  return metrics_;
}

// ---- inspection ----

double PpoAgent::value(const Eigen::VectorXd& obs)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("PpoAgent::value: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  normalizeInto(obs, eval_col_);
  return criticValue(eval_col_);
}

Eigen::VectorXd PpoAgent::policyMean(const Eigen::VectorXd& obs)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("PpoAgent::policyMean: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  normalizeInto(obs, eval_col_);
  return actor_.forward(eval_col_).col(0).cast<double>();
}

Eigen::VectorXd PpoAgent::currentStd() const
{
  if (sampledMode(std_mode_))
    return Eigen::VectorXd::Constant(act_dim_, std::exp(static_cast<double>(traj_log_std_[0])));
  if (std_mode_ == StdMode::Morph)
  {
    Eigen::VectorXd out(act_dim_);
    for (int i = 0; i < act_dim_; ++i)
      out[i] = nn::NormalUniformMixture<double>::stddev(static_cast<double>(actor_.gaussianHead().logStd()(i)),
                                                        morph_weight_, act_low_[i], act_high_[i]);
    return out;
  }
  return actor_.gaussianHead().logStd().cast<double>().array().exp().matrix();
}

Eigen::Ref<const Eigen::MatrixXf> PpoAgent::sampleLogStd() const
{
  return sample_log_std_.leftCols(static_cast<Eigen::Index>(buffer_.size()));
}

// ---- checkpoints ----

void PpoAgent::save(BinaryWriter& out, const SaveOptions& /*options*/) const
{
  // The rollout buffer is always written: it is at most one rollout, and an exact resume mid-rollout needs it.
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  out.write<int32_t>(obs_dim_);
  out.write<int32_t>(act_dim_);
  out.write<int32_t>(static_cast<int32_t>(std_mode_));
  out.write<int32_t>(config_.n_steps);
  out.write<int32_t>(parallel_envs_);
  out.write<uint8_t>(config_.normalize_observations ? 1 : 0);
  out.write<uint8_t>(config_.normalize_reward ? 1 : 0);
  actor_.save(out);
  critic_.save(out);
  actor_adam_.save(out);
  critic_adam_.save(out);
  buffer_.save(out);
  out.writeMatrix(sample_log_std_.leftCols(static_cast<Eigen::Index>(buffer_.size())));
  out.writeRng(rng_);
  out.writeMatrix(obs_stats_.mean());
  out.writeMatrix(obs_stats_.var());
  out.write<double>(obs_stats_.count());
  out.writeMatrix(ret_);
  out.write<double>(ret_stats_.mean()[0]);
  out.write<double>(ret_stats_.var()[0]);
  out.write<double>(ret_stats_.count());
  out.writeMatrix(traj_log_std_);
  out.write<uint8_t>(pending_ ? 1 : 0);
  out.writeMatrix(pending_obs_);
  out.writeMatrix(pending_norm_);
  out.writeMatrix(pending_sample_);
  out.writeMatrix(pending_log_std_);
  out.writeMatrix(pending_value_);
  out.writeMatrix(pending_log_prob_);
  out.writeMatrix(last_next_obs_);
  out.writeVector(last_done_);
  out.write<uint64_t>(steps_);
  out.write<uint64_t>(updates_);
  out.write<int32_t>(rollout_episodes_done_);
  out.write<float>(last_truncation_value_);
  out.write<float>(last_bootstrap_value_);
  out.write<double>(morph_weight_);
  out.write<uint64_t>(metrics_.size());
  for (const auto& [name, value] : metrics_)
  {
    out.writeString(name);
    out.write<double>(value);
  }
}

void PpoAgent::load(BinaryReader& in)
{
  in.expectTag(kTag);
  const auto version = in.read<uint32_t>();
  if (version != kVersion && version != 2)
    in.fail("ppo agent format version " + std::to_string(version) + ", expected 2 or " + std::to_string(kVersion));
  const auto expect = [&in](const char* what, int64_t got, int64_t mine)
  {
    if (got != mine)
      in.fail(std::string("ppo agent ") + what + " is " + std::to_string(got) + " in the data, " +
              std::to_string(mine) + " in this agent");
  };
  expect("obs_dim", in.read<int32_t>(), obs_dim_);
  expect("act_dim", in.read<int32_t>(), act_dim_);
  expect("std_mode", in.read<int32_t>(), static_cast<int32_t>(std_mode_));
  expect("n_steps", in.read<int32_t>(), config_.n_steps);
  expect("n_envs", in.read<int32_t>(), parallel_envs_);
  const int n = parallel_envs_;
  expect("normalize_observations", in.read<uint8_t>(), config_.normalize_observations ? 1 : 0);
  expect("normalize_reward", in.read<uint8_t>(), config_.normalize_reward ? 1 : 0);

  // Everything is read into copies and committed at the end: a failed load leaves the agent untouched.
  nn::Mlp<float> actor(actor_);
  actor.load(in);
  nn::Mlp<float> critic(critic_);
  critic.load(in);
  nn::Adam<float> actor_adam(actor_adam_);
  actor_adam.load(in);
  nn::Adam<float> critic_adam(critic_adam_);
  critic_adam.load(in);
  RolloutBuffer buffer(buffer_);
  buffer.load(in);
  Eigen::MatrixXf log_std;
  in.readMatrix(log_std, true);
  if (log_std.rows() != act_dim_ || log_std.cols() != static_cast<Eigen::Index>(buffer.size()))
    in.fail("ppo agent per-sample log std is " + std::to_string(log_std.rows()) + "x" + std::to_string(log_std.cols()) +
            ", expected " + std::to_string(act_dim_) + "x" + std::to_string(buffer.size()));
  Rng rng;
  in.readRng(rng);
  Eigen::VectorXd obs_mean(obs_dim_), obs_var(obs_dim_);
  in.readMatrix(obs_mean);
  in.readMatrix(obs_var);
  const auto obs_count = in.read<double>();
  Eigen::VectorXd ret(n);
  in.readMatrix(ret);
  const auto ret_mean = in.read<double>();
  const auto ret_var = in.read<double>();
  const auto ret_count = in.read<double>();
  Eigen::VectorXf traj_log_std(n);
  in.readMatrix(traj_log_std);
  const bool pending = in.read<uint8_t>() != 0;
  Eigen::MatrixXd pending_obs(obs_dim_, n);
  Eigen::MatrixXf pending_norm(obs_dim_, n), pending_sample(act_dim_, n), pending_log_std(act_dim_, n);
  Eigen::VectorXf pending_value(n), pending_log_prob(n);
  in.readMatrix(pending_obs);
  in.readMatrix(pending_norm);
  in.readMatrix(pending_sample);
  in.readMatrix(pending_log_std);
  in.readMatrix(pending_value);
  in.readMatrix(pending_log_prob);
  Eigen::MatrixXd last_next_obs(obs_dim_, n);
  in.readMatrix(last_next_obs);
  const std::vector<uint8_t> last_done = in.readVector<uint8_t>();
  if (static_cast<int>(last_done.size()) != n)
    in.fail("ppo agent has " + std::to_string(last_done.size()) + " episode-end flags, expected " + std::to_string(n));
  const auto steps = in.read<uint64_t>();
  const auto updates = in.read<uint64_t>();
  const auto rollout_episodes_done = in.read<int32_t>();
  const auto last_truncation_value = in.read<float>();
  const auto last_bootstrap_value = in.read<float>();
  // Format 2 predates the morph mode, which it cannot hold.
  const double morph_weight = version >= 3 ? in.read<double>() : morph_weight_;
  if (std_mode_ == StdMode::Morph && !(morph_weight >= 0.0 && morph_weight < 1.0))
    in.fail("ppo agent morph weight " + detail::num(morph_weight) + " lies outside [0, 1)");
  const auto n_metrics = in.read<uint64_t>();
  if (n_metrics > in.remaining())
    in.fail("ppo agent metrics count " + std::to_string(n_metrics) + " exceeds the data");
  Metrics metrics;
  for (uint64_t k = 0; k < n_metrics; ++k)
  {
    std::string name = in.readString();
    metrics[name] = in.read<double>();
  }
  RunningMeanStd obs_stats(obs_dim_, kStatsPrior);
  RunningMeanStd ret_stats(1, kStatsPrior);
  try
  {
    obs_stats.assign(obs_mean, obs_var, obs_count);
    ret_stats.assign(Eigen::VectorXd::Constant(1, ret_mean), Eigen::VectorXd::Constant(1, ret_var), ret_count);
  }
  catch (const InvalidArgument&)
  {
    in.fail("ppo agent normalizer statistics are invalid");
  }

  actor_ = std::move(actor);
  critic_ = std::move(critic);
  actor_adam_ = std::move(actor_adam);
  critic_adam_ = std::move(critic_adam);
  buffer_ = std::move(buffer);
  sample_log_std_.leftCols(log_std.cols()) = log_std;
  rng_ = rng;
  obs_stats_ = std::move(obs_stats);
  ret_ = ret;
  ret_stats_ = std::move(ret_stats);
  traj_log_std_ = traj_log_std;
  pending_ = pending;
  pending_obs_ = pending_obs;
  pending_norm_ = pending_norm;
  pending_sample_ = pending_sample;
  pending_log_std_ = pending_log_std;
  pending_value_ = pending_value;
  pending_log_prob_ = pending_log_prob;
  last_next_obs_ = last_next_obs;
  last_done_ = last_done;
  steps_ = steps;
  updates_ = updates;
  rollout_episodes_done_ = rollout_episodes_done;
  last_truncation_value_ = last_truncation_value;
  last_bootstrap_value_ = last_bootstrap_value;
  morph_weight_ = morph_weight;
  metrics_ = std::move(metrics);
}

}  // namespace snake_rl::rl
