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
#include "snake_rl/common/state_archive.h"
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

/// The observation rows the actor reads: all but a privileged tail, which only the critic sees.
int checkedActorInput(const env::Space& observation_space)
{
  const int p = observation_space.privileged;
  if (p < 0 || p >= observation_space.dim())
    throw InvalidArgument("PpoAgent: a privileged tail of " + std::to_string(p) + " in an observation of " +
                          std::to_string(observation_space.dim()) + " leaves the actor nothing to observe");
  return observation_space.dim() - p;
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
    actor_in_(checkedActorInput(observation_space)),
    act_dim_(checkedActDim(action_space)),
    act_low_(action_space.low),
    act_high_(action_space.high),
    s_(initialState(config_, std_mode_, obs_dim_, actor_in_, act_dim_, seed)),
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
    s_.morph_weight = config_.morph_weight_init;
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
  s_.traj_log_std.setConstant(n, centre);
  s_.ret.setZero(n);
  s_.pending_obs.setZero(obs_dim_, n);
  s_.pending_norm.setZero(obs_dim_, n);
  s_.pending_sample.setZero(act_dim_, n);
  s_.pending_log_std.setZero(act_dim_, n);
  s_.pending_value.setZero(n);
  s_.pending_log_prob.setZero(n);
  s_.last_next_obs.setZero(obs_dim_, n);
  s_.last_done.assign(static_cast<size_t>(n), 1);
  for (auto& v : step_vectors_)
    v.setZero(n);
  last_values_.setZero(n);
  action_out_.setZero(act_dim_, n);
}

void PpoAgent::setParallelEnvs(int n)
{
  if (n == parallel_envs_)
    return;
  if (s_.pending || s_.steps > 0 || s_.buffer.steps() > 0)
    throw ConfigError("trainer.num_envs: the ppo agent's number of envs is fixed once it has seen a transition");
  if (n >= 1 && config_.n_steps % n != 0)
    detail::badKey("n_steps", "must be a multiple of trainer.num_envs (" + std::to_string(n) + "), got " +
                                  std::to_string(config_.n_steps));
  Agent::setParallelEnvs(n);
  s_.buffer =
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
    const double z = (obs[i] - s_.obs_stats.mean()[i]) / std::sqrt(s_.obs_stats.var()[i] + kNormEpsilon);
    out(i) = static_cast<float>(std::clamp(z, -config_.obs_clip, config_.obs_clip));
  }
}

void PpoAgent::updateObsStats(const Eigen::Ref<const Eigen::VectorXd>& obs)
{
  s_.obs_stats.update(obs);
}

float PpoAgent::scaleReward(int env, double reward, bool done)
{
  // VecNormalize(norm_reward): divide by the std of the running discounted return (one per env, one shared
  // statistic), which resets at episode ends.
  double& ret = s_.ret[env];
  ret = ret * config_.gamma + reward;
  s_.ret_stats.update(Eigen::Map<const Eigen::VectorXd>(&ret, 1));
  const double scaled =
      std::clamp(reward / std::sqrt(s_.ret_stats.var()[0] + kNormEpsilon), -config_.reward_clip, config_.reward_clip);
  if (done)
    ret = 0.0;
  return static_cast<float>(scaled);
}

double PpoAgent::criticValue(const Eigen::MatrixXf& obs_col)
{
  return static_cast<double>(s_.critic.forward(obs_col)(0, 0));
}

Eigen::MatrixXd PpoAgent::predict(const Eigen::MatrixXd& obs, bool explore)
{
  if (obs.rows() != obs_dim_)
    throw ShapeError("PpoAgent::predict: observation has " + std::to_string(obs.rows()) + " entries, expected " +
                     std::to_string(obs_dim_));
  if (!obs.allFinite())
    throw InvalidArgument("PpoAgent::predict: observation is not finite");
  Eigen::MatrixXd actions(act_dim_, obs.cols());
  eval_col_.resize(obs_dim_, 1);
  // Column by column, through the one-column forward pass: an action never depends on which other
  // observations share the call.
  for (Eigen::Index c = 0; c < obs.cols(); ++c)
  {
    normalizeColumn(obs.col(c), eval_col_.col(0));
    const auto mean = s_.actor.forward(actorRows(eval_col_));
    if (!explore)
    {
      for (int i = 0; i < act_dim_; ++i)
        actions(i, c) = std::clamp(static_cast<double>(mean(i, 0)), act_low_[i], act_high_[i]);
      continue;
    }
    // An exploring evaluation: a sample of the current policy (the per-trajectory std modes: training env 0's
    // std), clipped; the training envs' pending step is left alone.
    if (std_mode_ == StdMode::Morph)
    {
      Mixture::sample(mean, s_.actor.gaussianHead().logStd(), static_cast<float>(s_.morph_weight), box_low_, box_high_,
                      s_.rng, eval_sample_);
      for (int i = 0; i < act_dim_; ++i)
        actions(i, c) = std::clamp(static_cast<double>(eval_sample_(i, 0)), act_low_[i], act_high_[i]);
      continue;
    }
    for (int i = 0; i < act_dim_; ++i)
    {
      const float log_std = sampledMode(std_mode_) ? s_.traj_log_std[0] : s_.actor.gaussianHead().logStd()(i);
      const double sample = static_cast<double>(mean(i, 0) + std::exp(log_std) * static_cast<float>(normal(s_.rng)));
      actions(i, c) = std::clamp(sample, act_low_[i], act_high_[i]);
    }
  }
  return actions;
}

Eigen::MatrixXd PpoAgent::act(const Eigen::MatrixXd& obs)
{
  if (obs.rows() != obs_dim_ || obs.cols() != parallel_envs_)
    throw ShapeError("PpoAgent::act: observations are " + std::to_string(obs.rows()) + "x" +
                     std::to_string(obs.cols()) + ", expected " + std::to_string(obs_dim_) + "x" +
                     std::to_string(parallel_envs_));
  if (!obs.allFinite())
    throw InvalidArgument("PpoAgent::act: an observation is not finite");
  s_.pending_obs = obs;
  actPending();
  return action_out_;
}

void PpoAgent::actPending()
{
  const int n = parallel_envs_;
  for (int e = 0; e < n; ++e)
  {
    normalizeColumn(s_.pending_obs.col(e), s_.pending_norm.col(e));
    if (sampledMode(std_mode_))
      s_.pending_log_std.col(e).setConstant(s_.traj_log_std[e]);
    else
      s_.pending_log_std.col(e) = s_.actor.gaussianHead().logStd();
  }
  const auto mean = s_.actor.forward(actorRows(s_.pending_norm));
  if (std_mode_ == StdMode::Morph)
  {
    const auto w = static_cast<float>(s_.morph_weight);
    Mixture::sample(mean, s_.pending_log_std, w, box_low_, box_high_, s_.rng, s_.pending_sample);
    Mixture::logProb(mean, s_.pending_log_std, w, box_low_, box_high_, s_.pending_sample, log_prob1_);
  }
  else
  {
    // The same draws as GaussianHead::sample, with the std of the current mode; env by env.
    for (int e = 0; e < n; ++e)
      for (int i = 0; i < act_dim_; ++i)
        s_.pending_sample(i, e) = mean(i, e) + std::exp(s_.pending_log_std(i, e)) * static_cast<float>(normal(s_.rng));
    nn::GaussianHead<float>::logProb(mean, s_.pending_log_std, s_.pending_sample, log_prob1_);
  }
  s_.pending_log_prob = log_prob1_.transpose();
  s_.pending_value = s_.critic.forward(s_.pending_norm).row(0).transpose();
  s_.pending = true;
  for (int e = 0; e < n; ++e)
    for (int i = 0; i < act_dim_; ++i)
      action_out_(i, e) = std::clamp(static_cast<double>(s_.pending_sample(i, e)), act_low_[i], act_high_[i]);
}

void PpoAgent::episodeStart(int env)
{
  if (env < 0 || env >= parallel_envs_)
    throw InvalidArgument("PpoAgent::episodeStart: env " + std::to_string(env) + " of " +
                          std::to_string(parallel_envs_));
  sampleTrajectoryStd(env);
}

void PpoAgent::sampleTrajectoryStd(int env)
{
  if (std_mode_ == StdMode::Uniform)
  {
    s_.traj_log_std[env] =
        static_cast<float>(std::log(uniform(s_.rng, config_.uniform_std_low, config_.uniform_std_high)));
  }
  else if (std_mode_ == StdMode::Normal)
  {
    const double s = normal(s_.rng, config_.normal_std_mean, config_.normal_std_stddev);
    s_.traj_log_std[env] = static_cast<float>(std::log(std::max(s, config_.normal_std_min)));
  }
}

void PpoAgent::observe(const ParallelStep& step)
{
  const int n = parallel_envs_;
  if (!s_.pending)
    throw InvalidArgument("PpoAgent::observe: no act preceded this step");
  if (step.obs.rows() != obs_dim_ || step.obs.cols() != n || step.obs != s_.pending_obs)
    throw InvalidArgument("PpoAgent::observe: obs are not the observations of the last act");
  if (step.actions.rows() != act_dim_ || step.actions.cols() != n || step.rewards.size() != n ||
      step.next_obs.rows() != obs_dim_ || step.next_obs.cols() != n || static_cast<int>(step.terminated.size()) != n ||
      static_cast<int>(step.truncated.size()) != n || static_cast<int>(step.interrupted.size()) != n)
    throw ShapeError("PpoAgent::observe: the step's shapes do not match " + std::to_string(n) + " envs");
  for (int e = 0; e < n; ++e)
  {
    if (step.interrupted[static_cast<size_t>(e)])
      continue;
    if (!step.next_obs.col(e).allFinite() || !std::isfinite(step.rewards[e]))
      throw InvalidArgument("PpoAgent::observe: env " + std::to_string(e) + "'s next_obs or reward is not finite");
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
    truncation_value = s_.pending_value[env];
    s_.ret[env] = 0.0;
    s_.last_next_obs.col(env) = s_.pending_obs.col(env);
  }
  else
  {
    const bool done = terminated || truncated;
    if (config_.normalize_observations)
      updateObsStats(s_.pending_obs.col(env));
    r = config_.normalize_reward ? scaleReward(env, reward, done) : static_cast<float>(reward);
    if (truncated && !terminated)
    {
      // The cut episode's future still counts: bootstrap with V of its final observation.
      normalizeColumn(next_obs, obs_col_.col(0));
      truncation_value = static_cast<float>(criticValue(obs_col_));
      s_.last_truncation_value = truncation_value;
    }
    s_.last_next_obs.col(env) = next_obs;
    ++s_.steps;
    if (done)
      ++s_.rollout_episodes_done;
  }
  step_vectors_[0][env] = r;
  step_vectors_[1][env] = s_.pending_value[env];
  step_vectors_[2][env] = s_.pending_log_prob[env];
  step_vectors_[3][env] = terminated ? 1.0f : 0.0f;
  step_vectors_[4][env] = truncated ? 1.0f : 0.0f;
  step_vectors_[5][env] = truncation_value;
  s_.last_done[static_cast<size_t>(env)] = (terminated || truncated) ? 1 : 0;
}

void PpoAgent::commitStep()
{
  s_.pending = false;
  // The unclipped samples are stored: their log-probs are what the ratio compares against.
  s_.buffer.add(s_.pending_norm, s_.pending_sample, step_vectors_[0], step_vectors_[1], step_vectors_[2],
                step_vectors_[3], step_vectors_[4], step_vectors_[5]);
  const auto n = static_cast<Eigen::Index>(parallel_envs_);
  s_.sample_log_std.middleCols((static_cast<Eigen::Index>(s_.buffer.steps()) - 1) * n, n) = s_.pending_log_std;
  if (s_.buffer.full() || (config_.rollout_episodes > 0 && s_.rollout_episodes_done >= config_.rollout_episodes))
    update();
}

// ---- update ----

void PpoAgent::applyLearningRate()
{
  double frac = 1.0;
  if (config_.anneal_lr)
    frac = std::max(0.0, 1.0 - static_cast<double>(s_.steps) / static_cast<double>(config_.anneal_steps));
  s_.actor_adam.setLearningRate(config_.lr_actor * frac);
  s_.critic_adam.setLearningRate(config_.lr_critic * frac);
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

  const auto mean = s_.actor.forward(actorRows(batch.obs));
  if (sampledMode(std_mode_))
  {
    mb_log_std_.resize(act_dim_, m);
    for (Eigen::Index j = 0; j < m; ++j)
    {
      const size_t k = batch.indices[static_cast<size_t>(j)];
      if (k >= static_cast<size_t>(s_.sample_log_std.cols()))
        throw InvalidArgument("PpoAgent::policyLoss: sample index " + std::to_string(k) + " out of range");
      mb_log_std_.col(j) = s_.sample_log_std.col(static_cast<Eigen::Index>(k));
    }
  }
  else
  {
    mb_log_std_ = s_.actor.gaussianHead().logStd();
  }
  const auto w = static_cast<float>(s_.morph_weight);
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
    stats.entropy = static_cast<double>(s_.actor.gaussianHead().entropy());
  // Only the learned std depends on the parameters; the other modes' entropy is a constant.
  stats.total = stats.surrogate.loss - (std_mode_ == StdMode::Learned ? config_.ent_coef * stats.entropy : 0.0);

  if (backward)
  {
    s_.actor.zeroGrad();
    if (std_mode_ == StdMode::Learned)
    {
      s_.actor.gaussianHead().logProbBackward(mean, batch.actions, grad_log_probs_, grad_mean_);
      s_.actor.gaussianHead().entropyBackward(static_cast<float>(-config_.ent_coef));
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
    s_.actor.backward(grad_mean_, nn::Grads::Params);
  }
  return stats;
}

double PpoAgent::valueLoss(const RolloutBatch& batch, bool backward)
{
  const auto m = static_cast<Eigen::Index>(batch.size());
  const auto v = s_.critic.forward(batch.obs);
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
    s_.critic.zeroGrad();
    s_.critic.backward(grad_value_, nn::Grads::Params);
  }
  return sum * inv_m;
}

void PpoAgent::update()
{
  if (s_.buffer.steps() == 0)
    return;
  for (int e = 0; e < parallel_envs_; ++e)
  {
    last_values_[e] = 0.0f;
    if (!s_.last_done[static_cast<size_t>(e)])
    {
      normalizeColumn(s_.last_next_obs.col(e), obs_col_.col(0));
      last_values_[e] = static_cast<float>(criticValue(obs_col_));
    }
  }
  s_.last_bootstrap_value = last_values_[0];
  s_.buffer.computeReturnsAndAdvantage(last_values_, config_.gamma, config_.gae_lambda);
  applyLearningRate();

  const size_t n = s_.buffer.size();
  const size_t mb = std::min(static_cast<size_t>(config_.minibatch_size), n);
  if (measuresMove(std_mode_, config_))
  {
    // The policy mean on the whole rollout before the update, to measure how far the update moves it.
    all_indices_.resize(n);
    for (size_t k = 0; k < n; ++k)
      all_indices_[k] = k;
    s_.buffer.getBatch(all_indices_, move_batch_);
    mean_before_ = s_.actor.forward(actorRows(move_batch_.obs));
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
    s_.buffer.permutation(perm_);
    for (size_t start = 0; start < n; start += mb)
    {
      const size_t end = std::min(start + mb, n);
      mb_indices_.assign(perm_.begin() + static_cast<std::ptrdiff_t>(start),
                         perm_.begin() + static_cast<std::ptrdiff_t>(end));
      s_.buffer.getBatch(mb_indices_, batch_);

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
        nn::clipGradNorm(s_.actor.grads(), static_cast<float>(config_.max_grad_norm));
      s_.actor_adam.step(s_.actor);

      value_sum += valueLoss(batch_, true);
      ++value_batches;
      if (config_.max_grad_norm > 0.0)
        nn::clipGradNorm(s_.critic.grads(), static_cast<float>(config_.max_grad_norm));
      s_.critic_adam.step(s_.critic);
    }
  }

  if (std_mode_ == StdMode::Adaptive)
    adaptStd(policyMove());
  if (std_mode_ == StdMode::Morph)
    driveMorph(measuresMove(std_mode_, config_) ? policyMove() : 0.0);

  const double var_returns = variance(s_.buffer.returns());
  const double explained = var_returns == 0.0 ? std::numeric_limits<double>::quiet_NaN()
                                              : 1.0 - variance(s_.buffer.returns() - s_.buffer.values()) / var_returns;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto mean_of = [&](double sum, size_t count) { return count ? sum / static_cast<double>(count) : nan; };
  s_.metrics["losses/policy_loss"] = mean_of(policy_sum, batches);
  s_.metrics["losses/value_loss"] = mean_of(value_sum, value_batches);
  s_.metrics["losses/entropy"] = mean_of(entropy_sum, batches);
  s_.metrics["losses/approx_kl"] = mean_of(kl_sum, batches);
  s_.metrics["losses/clip_fraction"] = mean_of(clip_sum, batches);
  s_.metrics["losses/explained_variance"] = explained;
  s_.metrics["charts/learning_rate"] = s_.actor_adam.learningRate();
  s_.metrics["charts/learning_rate_critic"] = s_.critic_adam.learningRate();
  s_.metrics["charts/std"] = stdSummary();
  if (std_mode_ == StdMode::Morph)
    s_.metrics["charts/morph_weight"] = s_.morph_weight;
  s_.metrics["charts/updates"] = static_cast<double>(s_.updates + 1);
  s_.metrics["charts/rollout_steps"] = static_cast<double>(n);

  s_.buffer.reset();
  s_.rollout_episodes_done = 0;
  ++s_.updates;
}

double PpoAgent::policyMove()
{
  const auto after = s_.actor.forward(actorRows(move_batch_.obs));
  const double move = std::sqrt((after.cast<double>() - mean_before_.cast<double>()).array().square().mean());
  s_.metrics["charts/policy_move"] = move;
  return move;
}

void PpoAgent::driveMorph(double move)
{
  if (morphAdaptive(config_))
  {
    // The rule of adaptStd on the odds w / (1 - w), so that w approaches neither 0 nor 1 in a fixed step.
    const double log_odds = std::log(s_.morph_weight) - std::log1p(-s_.morph_weight);
    const double step = std::log(config_.morph_rate) * (move < config_.morph_move_target ? 1.0 : -1.0);
    const double w = 1.0 / (1.0 + std::exp(-(log_odds + step)));
    s_.morph_weight = std::clamp(w, config_.morph_weight_min, config_.morph_weight_max);
  }
  else
  {
    const double frac = std::min(1.0, static_cast<double>(s_.steps) / static_cast<double>(config_.anneal_steps));
    s_.morph_weight = config_.morph_weight_init + (config_.morph_weight_final - config_.morph_weight_init) * frac;
  }
}

void PpoAgent::adaptStd(double move)
{
  const double factor =
      move < config_.adaptive_move_target ? config_.adaptive_std_rate : 1.0 / config_.adaptive_std_rate;
  auto log_std = s_.actor.gaussianHead().logStd();
  const double lo = std::log(config_.adaptive_std_min);
  const double hi = std::log(config_.adaptive_std_max);
  for (Eigen::Index i = 0; i < log_std.size(); ++i)
    log_std(i) = static_cast<float>(std::clamp(static_cast<double>(log_std(i)) + std::log(factor), lo, hi));
}

double PpoAgent::stdSummary() const
{
  if (sampledMode(std_mode_))
  {
    const auto n = static_cast<Eigen::Index>(s_.buffer.size());
    if (n == 0)
      return s_.traj_log_std.cast<double>().array().exp().mean();
    return s_.sample_log_std.leftCols(n).cast<double>().array().exp().mean();
  }
  return currentStd().mean();
}

Metrics PpoAgent::metrics() const
{
  return s_.metrics;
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
  return s_.actor.forward(actorRows(eval_col_)).col(0).cast<double>();
}

Eigen::VectorXd PpoAgent::currentStd() const
{
  if (sampledMode(std_mode_))
    return Eigen::VectorXd::Constant(act_dim_, std::exp(static_cast<double>(s_.traj_log_std[0])));
  if (std_mode_ == StdMode::Morph)
  {
    Eigen::VectorXd out(act_dim_);
    for (int i = 0; i < act_dim_; ++i)
      out[i] = nn::NormalUniformMixture<double>::stddev(static_cast<double>(s_.actor.gaussianHead().logStd()(i)),
                                                        s_.morph_weight, act_low_[i], act_high_[i]);
    return out;
  }
  return s_.actor.gaussianHead().logStd().cast<double>().array().exp().matrix();
}

Eigen::Ref<const Eigen::MatrixXf> PpoAgent::sampleLogStd() const
{
  return s_.sample_log_std.leftCols(static_cast<Eigen::Index>(s_.buffer.size()));
}

PpoAgent::State PpoAgent::initialState(const PpoConfig& config, StdMode std_mode, int obs_dim, int actor_in,
                                       int act_dim, uint64_t seed)
{
  nn::Mlp<float> actor(
      makePpoNetwork(ppoNetwork(config, config.actor_hidden_sizes, actor_in, act_dim, nn::Head::Gaussian),
                     ppoInit(config, 0.01, initialLogStd(config, std_mode)), streamSeed(seed, 0)));
  nn::Mlp<float> critic(makePpoNetwork(ppoNetwork(config, config.critic_hidden_sizes, obs_dim, 1, nn::Head::Plain),
                                       ppoInit(config, 1.0, 0.0), streamSeed(seed, 1)));
  nn::Adam<float> actor_adam(actor.numParams(), nn::AdamConfig{config.lr_actor, 0.9, 0.999, config.adam_epsilon});
  nn::Adam<float> critic_adam(critic.numParams(), nn::AdamConfig{config.lr_critic, 0.9, 0.999, config.adam_epsilon});
  return State{std::move(actor),
               std::move(critic),
               std::move(actor_adam),
               std::move(critic_adam),
               RolloutBuffer(static_cast<size_t>(config.n_steps), obs_dim, act_dim, streamSeed(seed, 2)),
               Eigen::MatrixXf::Zero(act_dim, config.n_steps),
               Rng(streamSeed(seed, 3)),
               RunningMeanStd(obs_dim, kStatsPrior),
               RunningMeanStd(1, kStatsPrior)};
}

// ---- checkpoints ----

namespace
{
/// A normalizer as this format holds it: mean and variance as vectors, or as two scalars (`scalar`: the
/// return's), then the count. Read back through assign(), which refuses statistics that are not.
template <typename Stats, typename Archive>
void visitStats(Stats& stats, Archive& a, bool scalar)
{
  Eigen::VectorXd mean = stats.mean();
  Eigen::VectorXd var = stats.var();
  double count = stats.count();
  if (scalar)
  {
    a(mean[0]);
    a(var[0]);
  }
  else
  {
    a(mean);
    a(var);
  }
  a(count);
  if constexpr (Archive::kReading)
  {
    try
    {
      stats.assign(mean, var, count);
    }
    catch (const InvalidArgument&)
    {
      a.fail("normalizer statistics are invalid");
    }
  }
}
}  // namespace

template <typename S, typename Archive>
void PpoAgent::visitState(S& s, Archive& a) const
{
  // The sizes and modes this agent was built with: a checkpoint of another shape is refused, naming the key.
  a.expect("obs_dim", static_cast<int32_t>(obs_dim_));
  a.expect("act_dim", static_cast<int32_t>(act_dim_));
  a.expect("std_mode", static_cast<int32_t>(std_mode_));
  a.expect("n_steps", static_cast<int32_t>(config_.n_steps));
  a.expect("n_envs", static_cast<int32_t>(parallel_envs_));
  a.expect("normalize_observations", config_.normalize_observations);
  a.expect("normalize_reward", config_.normalize_reward);
  a(s.actor);
  a(s.critic);
  a(s.actor_adam);
  a(s.critic_adam);
  a(s.buffer);
  // The log std of the stored samples only (the rest of the rollout's columns are free).
  const auto stored = static_cast<Eigen::Index>(s.buffer.size());
  if constexpr (Archive::kReading)
  {
    Eigen::MatrixXf log_std;
    a.reader().readMatrix(log_std, true);
    if (log_std.rows() != act_dim_ || log_std.cols() != stored)
      a.fail("per-sample log std is " + std::to_string(log_std.rows()) + "x" + std::to_string(log_std.cols()) +
             ", expected " + std::to_string(act_dim_) + "x" + std::to_string(stored));
    s.sample_log_std.leftCols(stored) = log_std;
  }
  else
  {
    a.writer().writeMatrix(s.sample_log_std.leftCols(stored));
  }
  a(s.rng);
  visitStats(s.obs_stats, a, false);
  a(s.ret);
  visitStats(s.ret_stats, a, true);
  a(s.traj_log_std);
  a(s.pending);
  a(s.pending_obs);
  a(s.pending_norm);
  a(s.pending_sample);
  a(s.pending_log_std);
  a(s.pending_value);
  a(s.pending_log_prob);
  a(s.last_next_obs);
  a(s.last_done);
  a(s.steps);
  a(s.updates);
  a(s.rollout_episodes_done);
  a(s.last_truncation_value);
  a(s.last_bootstrap_value);
  // Version 2 predates the morph mode, which it cannot hold: the weight stays this agent's.
  if (a.version() >= 3)
    a(s.morph_weight);
  if constexpr (Archive::kReading)
    if (std_mode_ == StdMode::Morph && !(s.morph_weight >= 0.0 && s.morph_weight < 1.0))
      a.fail("morph weight " + detail::num(s.morph_weight) + " lies outside [0, 1)");
  a(s.metrics);
}

void PpoAgent::save(BinaryWriter& out, const SaveOptions& /*options*/) const
{
  // The rollout buffer is always written: it is at most one rollout, and an exact resume mid-rollout needs it.
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  StateWriter writer(out, "ppo agent", kVersion);
  visitState(s_, writer);
}

void PpoAgent::load(BinaryReader& in)
{
  in.expectTag(kTag);
  const auto version = in.read<uint32_t>();
  if (version != kVersion && version != 2)
    in.fail("ppo agent format version " + std::to_string(version) + ", expected 2 or " + std::to_string(kVersion));
  // Read into a copy (which has every shape this agent expects) and committed whole: a failed load leaves the
  // agent untouched.
  State loaded = s_;
  StateReader reader(in, "ppo agent", version);
  visitState(loaded, reader);
  s_ = std::move(loaded);
}

}  // namespace snake_rl::rl
