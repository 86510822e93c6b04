// DDPG: construction and initialization, acting with exploration, the replay-driven update (critic, actor,
// soft targets, and TD3's twin critics, delayed actor and target smoothing as options), parameter-noise
// adaptation, and bit-exact (de)serialization.
#include "snake_rl/rl/ddpg_agent.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <utility>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/common/worker_pool.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/parameters.h"

namespace snake_rl
{
namespace rl
{
namespace
{
constexpr char kTag[] = "snake_rl::rl::DdpgAgent";
constexpr uint32_t kVersion = 3;       // 2: TD3 options (twin critic, smoothing noise stream); 3: action diagnostics
constexpr double kNormEpsilon = 1e-8;  // added to the running variance before the square root

// One stream per component (the k*Stream numbers below), common/random.h.
uint64_t streamSeed(uint64_t seed, uint64_t stream)
{
  constexpr uint32_t kDdpgDomain = 0x64647067U;  // "ddpg"
  return snake_rl::streamSeed(seed, stream, kDdpgDomain);
}

// The component streams.
constexpr uint64_t kInitStream = 0;
constexpr uint64_t kReplayStream = 1;
constexpr uint64_t kActionNoiseStream = 2;
constexpr uint64_t kParamNoiseStream = 3;
constexpr uint64_t kActStream = 4;
constexpr uint64_t kTargetNoiseStream = 5;

const DdpgConfig& validated(const DdpgConfig& c)
{
  c.validate();
  return c;
}

int boxDim(const env::Space& space, const char* which)
{
  if (space.isDiscrete())
    throw InvalidArgument(std::string("DdpgAgent: the ") + which + " space is Discrete(" + std::to_string(space.n) +
                          "); DDPG needs a Box");
  if (space.dim() <= 0)
    throw InvalidArgument(std::string("DdpgAgent: the ") + which + " space has no dimensions");
  return space.dim();
}

}  // namespace

// ---- construction ----

DdpgAgent::DdpgAgent(const DdpgConfig& config, const env::Space& observation_space, const env::Space& action_space,
                     uint64_t seed)
  : config_(validated(config)),
    obs_dim_(boxDim(observation_space, "observation")),
    act_dim_(boxDim(action_space, "action")),
    activation_(nn::parseActivation(config_.activation)),
    use_param_noise_(config_.noise == "param"),
    actor_(ddpgActorNetwork(config_, obs_dim_, act_dim_, activation_)),
    critic_(ddpgCriticNetwork(config_, obs_dim_, act_dim_, activation_)),
    actor_target_(actor_.config()),
    critic_target_(critic_.config()),
    critic2_(critic_.config()),
    critic2_target_(critic_.config()),
    perturbed_actor_(actor_.config()),
    adaptive_actor_(actor_.config()),
    actor_adam_(actor_.numParams(), nn::AdamConfig{config_.actor_lr}),
    critic_adam_(critic_.numParams(), nn::AdamConfig{config_.critic_lr}),
    critic2_adam_(critic_.numParams(), nn::AdamConfig{config_.critic_lr}),
    replay_(static_cast<size_t>(config_.buffer_size), obs_dim_, act_dim_, streamSeed(seed, kReplayStream)),
    action_noise_(makeActionNoise(streamSeed(seed, kActionNoiseStream))),
    param_noise_(streamSeed(seed, kParamNoiseStream),
                 AdaptiveParamNoiseConfig{config_.param_noise_initial_stddev, config_.param_noise_target,
                                          config_.param_noise_adoption}),
    obs_rms_(obs_dim_),
    rng_(streamSeed(seed, kActStream)),
    target_rng_(streamSeed(seed, kTargetNoiseStream))
{
  const Eigen::VectorXd& low = action_space.low;
  const Eigen::VectorXd& high = action_space.high;
  for (int i = 0; i < act_dim_; ++i)
    if (!std::isfinite(low(i)) || !std::isfinite(high(i)) || !(low(i) < high(i)))
      throw InvalidArgument("DdpgAgent: action bound " + std::to_string(i) + " is [" + detail::num(low(i)) + ", " +
                            detail::num(high(i)) + "]; the tanh actor needs finite bounds with low < high");
  action_low_ = low;
  action_center_ = (high + low) / 2.0;
  action_scale_ = (high - low) / 2.0;

  Rng init_rng(streamSeed(seed, kInitStream));
  buildNetworks(init_rng);
  if (use_param_noise_)
    perturbActor();
  refreshNormalizer();

  const auto b = static_cast<Eigen::Index>(config_.batch_size);
  obs_n_.resize(obs_dim_, b);
  next_obs_n_.resize(obs_dim_, b);
  targets_.resize(1, b);
  next_actions_.resize(act_dim_, b);
  q_next_.resize(1, b);
  q_next2_.resize(1, b);
  q_grad2_.resize(1, b);
  q_grad_.resize(1, b);
  dq_da_.resize(act_dim_, b);
  actions_a_.resize(act_dim_, b);
  obs1_.resize(obs_dim_, 1);
  obs1_n_.resize(obs_dim_, 1);
  obs_f_.resize(obs_dim_);
  next_obs_f_.resize(obs_dim_);
  action_f_.resize(act_dim_);
}

DdpgAgent::~DdpgAgent() = default;

void DdpgAgent::buildNetworks(Rng& init_rng)
{
  // The paper's init: hidden layers U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases, the output
  // layers U(-3e-3, 3e-3). Actor first, then critic, from one stream.
  nn::InitConfig init;
  init.weights = nn::WeightInit::FanInUniform;
  init.bias = nn::BiasInit::FanInUniform;
  for (nn::Mlp<float>* net : {&actor_, &critic_})
  {
    net->initialize(init, init_rng);
    initDdpgFinalLayer(net->layer(net->numLayers() - 1), config_.final_layer_init, init_rng);
  }
  // The twin is drawn after both, so plain DDPG's initial weights do not depend on the option.
  if (config_.twin_critics)
  {
    critic2_.initialize(init, init_rng);
    initDdpgFinalLayer(critic2_.layer(critic2_.numLayers() - 1), config_.final_layer_init, init_rng);
  }
  actor_target_.copyFrom(actor_);
  critic_target_.copyFrom(critic_);
  critic2_target_.copyFrom(critic2_);
  perturbed_actor_.copyFrom(actor_);
  adaptive_actor_.copyFrom(actor_);
}

std::unique_ptr<ActionNoise> DdpgAgent::makeActionNoise(uint64_t seed) const
{
  if (config_.noise == "ou")
  {
    OrnsteinUhlenbeckConfig ou;
    ou.theta = config_.ou_theta;
    ou.sigma = config_.ou_sigma;
    ou.dt = config_.ou_dt;
    return std::make_unique<OrnsteinUhlenbeckNoise>(act_dim_, seed, ou);
  }
  if (config_.noise == "gaussian")
    return std::make_unique<GaussianNoise>(act_dim_, seed, config_.gaussian_sigma);
  return nullptr;
}

double DdpgAgent::paramNoiseStddev() const
{
  return use_param_noise_ ? param_noise_.current() : 0.0;
}

// ---- observation normalization ----

void DdpgAgent::refreshNormalizer()
{
  if (!config_.normalize_observations)
    return;
  norm_mean_ = obs_rms_.mean().cast<float>();
  norm_inv_std_ = (obs_rms_.var().array() + kNormEpsilon).rsqrt().matrix().cast<float>();
}

void DdpgAgent::normalizeInto(const Eigen::Ref<const Eigen::MatrixXf>& raw, Eigen::MatrixXf& out) const
{
  out.resize(raw.rows(), raw.cols());  // keeps the allocation when the shape is unchanged
  if (!config_.normalize_observations)
  {
    out = raw;
    return;
  }
  const auto clip = static_cast<float>(config_.observation_clip);
  out = ((raw.colwise() - norm_mean_).array().colwise() * norm_inv_std_.array()).max(-clip).min(clip).matrix();
}

// ---- acting ----

Eigen::VectorXd DdpgAgent::act(const Eigen::VectorXd& obs, bool explore)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("DdpgAgent::act: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  if (!obs.allFinite())
    throw InvalidArgument("DdpgAgent::act: observation is not finite");
  Eigen::VectorXd action(act_dim_);
  if (explore && steps_observed_ < config_.random_steps)
  {
    for (int i = 0; i < act_dim_; ++i)
      action(i) = action_low_(i) + 2.0 * action_scale_(i) * uniform01(rng_);
    return action;
  }
  obs1_.col(0) = obs.cast<float>();
  normalizeInto(obs1_, obs1_n_);
  const bool perturbed = explore && use_param_noise_;
  const auto a = (perturbed ? perturbed_actor_ : actor_).forward(obs1_n_);  // (act_dim x 1) in [-1, 1]
  const Eigen::VectorXd* noise = explore && action_noise_ ? &action_noise_->sample() : nullptr;
  for (int i = 0; i < act_dim_; ++i)
  {
    double u = static_cast<double>(a(i, 0));
    if (noise != nullptr)
      u += (*noise)(i);
    u = std::clamp(u, -1.0, 1.0);
    action(i) = action_center_(i) + action_scale_(i) * u;
  }
  return action;
}

void DdpgAgent::episodeStart()
{
  if (action_noise_)
    action_noise_->reset();
  if (use_param_noise_)
    perturbActor();
}

void DdpgAgent::perturbActor()
{
  param_noise_.perturb(actor_.params(), perturbed_actor_.params());
}

// ---- learning ----

void DdpgAgent::observe(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
                        const Eigen::VectorXd& next_obs, bool terminated, bool truncated)
{
  if (obs.size() != obs_dim_ || next_obs.size() != obs_dim_ || action.size() != act_dim_)
    throw ShapeError("DdpgAgent::observe: obs " + std::to_string(obs.size()) + ", action " +
                     std::to_string(action.size()) + ", next_obs " + std::to_string(next_obs.size()) +
                     " entries; expected " + std::to_string(obs_dim_) + ", " + std::to_string(act_dim_) + ", " +
                     std::to_string(obs_dim_));
  obs_f_ = obs.cast<float>();
  next_obs_f_ = next_obs.cast<float>();
  for (int i = 0; i < act_dim_; ++i)
    action_f_(i) = static_cast<float>(std::clamp((action(i) - action_center_(i)) / action_scale_(i), -1.0, 1.0));
  // The buffer rejects NaN/Inf before anything here has changed.
  replay_.add(obs_f_, action_f_, static_cast<float>(reward), next_obs_f_, terminated, truncated);
  ++steps_observed_;

  if (config_.normalize_observations)
  {
    obs_rms_.update(obs);
    refreshNormalizer();
  }

  if (use_param_noise_)
  {
    if (config_.param_noise_reperturb_every > 0 &&
        steps_observed_ % static_cast<uint64_t>(config_.param_noise_reperturb_every) == 0)
      perturbActor();
    if (steps_observed_ % static_cast<uint64_t>(config_.param_noise_adapt_every) == 0 &&
        replay_.size() >= static_cast<size_t>(config_.batch_size))
      adaptParamNoise();
  }

  if (steps_observed_ >= config_.learning_starts && replay_.size() >= static_cast<size_t>(config_.batch_size) &&
      steps_observed_ % static_cast<uint64_t>(config_.train_frequency) == 0)
  {
    for (int g = 0; g < config_.gradient_steps; ++g)
    {
      replay_.sample(static_cast<size_t>(config_.batch_size), batch_);
      update(batch_);
    }
  }
}

void DdpgAgent::criticTargets(const Batch& batch, Eigen::MatrixXf& targets)
{
  const auto b = static_cast<Eigen::Index>(batch.size());
  if (batch.next_obs.rows() != obs_dim_ || batch.next_obs.cols() != b || batch.rewards.size() != b ||
      batch.terminated.size() != b)
    throw ShapeError("DdpgAgent::criticTargets: batch of " + std::to_string(b) + " transitions has next_obs " +
                     std::to_string(batch.next_obs.rows()) + "x" + std::to_string(batch.next_obs.cols()) + ", " +
                     std::to_string(batch.rewards.size()) + " rewards, " + std::to_string(batch.terminated.size()) +
                     " terminated flags");
  normalizeInto(batch.next_obs, next_obs_n_);
  next_actions_ = actor_target_.forward(next_obs_n_);  // (act_dim x B) in [-1, 1]
  if (config_.target_noise > 0.0)
  {
    // TD3's target policy smoothing: the target values a small neighbourhood of mu'(s'), not one point of a
    // critic the actor may have learned to exploit.
    const double clip = config_.target_noise_clip;
    for (Eigen::Index j = 0; j < b; ++j)
      for (Eigen::Index i = 0; i < act_dim_; ++i)
      {
        const double eps = std::clamp(config_.target_noise * normal(target_rng_), -clip, clip);
        next_actions_(i, j) = static_cast<float>(std::clamp(static_cast<double>(next_actions_(i, j)) + eps, -1.0, 1.0));
      }
  }
  // Q'_1(s', a') into q_next_ and, with twin critics, Q'_2(s', a') into q_next2_: on two threads if there are.
  forEachCritic(
      [this](size_t k) {
        (k == 0 ? q_next_ : q_next2_) = (k == 0 ? critic_target_ : critic2_target_).forward(next_obs_n_, next_actions_);
      });
  if (config_.twin_critics)
    q_next_ = q_next_.cwiseMin(q_next2_);  // clipped double Q
  targets.resize(1, b);
  const auto scale = static_cast<float>(config_.reward_scale);
  const auto gamma = static_cast<float>(config_.gamma);
  // Truncation still bootstraps: only a terminal state has no future value.
  for (Eigen::Index j = 0; j < b; ++j)
    targets(0, j) = scale * batch.rewards(j) + gamma * (1.0f - batch.terminated(j)) * q_next_(0, j);
}

void DdpgAgent::forEachCritic(const std::function<void(size_t)>& fn)
{
  // Two independent networks, each with its own workspaces: the same numbers on one thread or two.
  if (!config_.twin_critics)
    fn(0);
  else if (pool_ != nullptr && pool_->threads() > 1)
    pool_->run(2, fn);
  else
  {
    fn(0);
    fn(1);
  }
}

double DdpgAgent::criticStep(nn::Mlp<float>& critic, nn::Adam<float>& adam, const Batch& batch, double* mean_q,
                             Eigen::MatrixXf& q_grad)
{
  // MSE to the targets, plus L2 on the weights
  critic.zeroGrad();
  const auto q = critic.forward(obs_n_, batch.actions);
  if (mean_q != nullptr)
    *mean_q = q.cast<double>().mean();
  const double loss = nn::mseLoss<float>(q, targets_, q_grad);
  critic.backward(q_grad, nn::Grads::Params);
  if (config_.critic_weight_decay > 0.0)
  {
    const auto wd = static_cast<float>(config_.critic_weight_decay);
    for (nn::Index k = 0; k < critic.numLayers(); ++k)
    {
      nn::Dense<float>& layer = critic.layer(k);
      layer.weightGrad() += wd * layer.weight();
    }
  }
  if (config_.max_grad_norm > 0.0)
    nn::clipGradNorm(critic.grads(), static_cast<float>(config_.max_grad_norm));
  adam.step(critic);
  return loss;
}

double DdpgAgent::actorLossAndGrad(const Eigen::Ref<const Eigen::MatrixXf>& obs_n)
{
  const Eigen::Index b = obs_n.cols();
  actor_.zeroGrad();
  const auto mu = actor_.forward(obs_n);
  const auto q = critic_.forward(obs_n, mu);
  const double loss = -q.cast<double>().mean();
  // d(-mean Q)/dQ_j = -1/B; the critic passes dQ/da back (its own gradients untouched), the actor takes it on.
  q_grad_.setConstant(1, b, -1.0f / static_cast<float>(b));
  critic_.backward(q_grad_, nn::Grads::Input);
  actor_.backward(critic_.sideInputGrad(), nn::Grads::Params);
  return loss;
}

void DdpgAgent::update(const Batch& batch)
{
  const auto b = static_cast<Eigen::Index>(batch.size());
  if (b == 0 || batch.obs.rows() != obs_dim_ || batch.obs.cols() != b || batch.actions.rows() != act_dim_ ||
      batch.actions.cols() != b)
    throw ShapeError("DdpgAgent::update: batch of " + std::to_string(b) + " transitions has obs " +
                     std::to_string(batch.obs.rows()) + "x" + std::to_string(batch.obs.cols()) + " and actions " +
                     std::to_string(batch.actions.rows()) + "x" + std::to_string(batch.actions.cols()));
  criticTargets(batch, targets_);
  normalizeInto(batch.obs, obs_n_);

  const Batch* shared = &batch;
  forEachCritic(
      [this, shared](size_t k)
      {
        if (k == 0)
          q_loss_ = criticStep(critic_, critic_adam_, *shared, &q_values_, q_grad_);
        else
          q2_loss_ = criticStep(critic2_, critic2_adam_, *shared, nullptr, q_grad2_);
      });
  ++updates_;
  if (updates_ % static_cast<uint64_t>(config_.policy_delay) != 0)
    return;

  // actor: ascend Q_1(s, mu(s)) through the freshly updated critic
  actor_loss_ = actorLossAndGrad(obs_n_);
  {
    const auto mu = actor_.output();
    action_abs_mean_ = mu.cwiseAbs().cast<double>().mean();
    action_saturation_ = (mu.array().abs() > 0.99f).cast<double>().mean();
    action_bias_ = mu.cast<double>().rowwise().mean().cwiseAbs().maxCoeff();
    // sideInputGrad() is d(-mean Q)/da: -dQ/da / B per column.
    dq_da_abs_mean_ = critic_.sideInputGrad().cwiseAbs().cast<double>().mean() * static_cast<double>(b);
  }
  if (config_.max_grad_norm > 0.0)
    nn::clipGradNorm(actor_.grads(), static_cast<float>(config_.max_grad_norm));
  actor_adam_.step(actor_);

  const auto tau = static_cast<float>(config_.tau);
  actor_target_.softUpdateFrom(actor_, tau);
  critic_target_.softUpdateFrom(critic_, tau);
  if (config_.twin_critics)
    critic2_target_.softUpdateFrom(critic2_, tau);
}

double DdpgAgent::actorLoss(const Eigen::MatrixXf& obs, Eigen::VectorXf* grad)
{
  if (obs.rows() != obs_dim_ || obs.cols() == 0)
    throw ShapeError("DdpgAgent::actorLoss: observations are " + std::to_string(obs.rows()) + "x" +
                     std::to_string(obs.cols()) + ", expected " + std::to_string(obs_dim_) + " rows");
  saved_grads_ = actor_.grads();
  Eigen::MatrixXf obs_n;
  normalizeInto(obs, obs_n);
  const double loss = actorLossAndGrad(obs_n);
  if (grad != nullptr)
    *grad = actor_.grads();
  actor_.grads() = saved_grads_;
  return loss;
}

double DdpgAgent::adaptParamNoise()
{
  if (!use_param_noise_)
    throw InvalidArgument("DdpgAgent::adaptParamNoise: noise is '" + config_.noise + "', not param");
  if (replay_.size() == 0)
    throw InvalidArgument("DdpgAgent::adaptParamNoise: the replay buffer is empty");
  replay_.sample(static_cast<size_t>(config_.batch_size), batch_);
  normalizeInto(batch_.obs, obs_n_);
  // A fresh perturbation at the current stddev (baselines' adaptive actor), so the distance measures this
  // stddev and not the one the acting copy was drawn with an episode ago.
  param_noise_.perturb(actor_.params(), adaptive_actor_.params());
  actions_a_ = actor_.forward(obs_n_);
  const double distance = actionSpaceDistance(actions_a_, adaptive_actor_.forward(obs_n_));
  param_noise_.adapt(distance);
  param_noise_distance_ = distance;
  ++adaptations_;
  return distance;
}

Metrics DdpgAgent::metrics() const
{
  Metrics m;
  if (updates_ > 0)
  {
    m["losses/q_loss"] = q_loss_;
    m["losses/actor_loss"] = actor_loss_;
    m["losses/q_values"] = q_values_;
    if (std::isfinite(action_abs_mean_))
    {
      m["charts/action_abs_mean"] = action_abs_mean_;
      m["charts/action_saturation"] = action_saturation_;
      m["charts/action_bias"] = action_bias_;
      m["charts/dq_da_abs_mean"] = dq_da_abs_mean_;
    }
    if (config_.twin_critics)
      m["losses/q2_loss"] = q2_loss_;
  }
  if (use_param_noise_ && (updates_ > 0 || adaptations_ > 0))
  {
    m["charts/param_noise_stddev"] = param_noise_.current();
    if (adaptations_ > 0)
      m["charts/param_noise_distance"] = param_noise_distance_;
  }
  return m;
}

// ---- serialization ----

void DdpgAgent::save(BinaryWriter& out, const SaveOptions& options) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  out.writeString(algorithm());
  out.write<int32_t>(obs_dim_);
  out.write<int32_t>(act_dim_);
  out.writeString(config_.noise);
  out.write<uint8_t>(config_.normalize_observations ? 1 : 0);
  out.write<uint64_t>(steps_observed_);
  out.write<uint64_t>(updates_);
  out.write<uint64_t>(adaptations_);
  out.writeRng(rng_);
  actor_.save(out);
  critic_.save(out);
  actor_target_.save(out);
  critic_target_.save(out);
  perturbed_actor_.save(out);
  actor_adam_.save(out);
  critic_adam_.save(out);
  out.write<uint8_t>(action_noise_ ? 1 : 0);
  if (action_noise_)
    action_noise_->save(out);
  param_noise_.save(out);
  obs_rms_.save(out);
  out.write<double>(q_loss_);
  out.write<double>(actor_loss_);
  out.write<double>(q_values_);
  out.write<double>(param_noise_distance_);
  // version 2: the twin critic and the smoothing noise
  out.write<uint8_t>(config_.twin_critics ? 1 : 0);
  if (config_.twin_critics)
  {
    critic2_.save(out);
    critic2_target_.save(out);
    critic2_adam_.save(out);
    out.write<double>(q2_loss_);
  }
  out.writeRng(target_rng_);
  // version 3: the last actor step's diagnostics, so a resumed run reports what the original did
  for (const double d : {action_abs_mean_, action_saturation_, action_bias_, dq_da_abs_mean_})
    out.write<double>(d);
  // Last: the replay buffer's own load is all-or-nothing, so it can be the final step of ours.
  replay_.save(out, options.include_replay);
}

void DdpgAgent::load(BinaryReader& in)
{
  in.expectTag(kTag);
  // Version 1 (before the TD3 options) reads as plain DDPG: no twin critic, no smoothing noise to continue.
  const auto version = in.read<uint32_t>();
  if (version < 1 || version > kVersion)
    in.fail("DdpgAgent format version " + std::to_string(version) + ", expected 1 to " + std::to_string(kVersion));
  if (version == 1 && (config_.twin_critics || config_.target_noise > 0.0))
    in.fail("DdpgAgent format version 1 predates twin_critics and target_noise; this agent uses them");
  const std::string algo = in.readString();
  if (algo != algorithm())
    in.fail("checkpoint holds a '" + algo.substr(0, 64) + "' agent, this one is '" + algorithm() + "'");
  detail::readExpected<int32_t>(in, "DdpgAgent obs_dim", obs_dim_);
  detail::readExpected<int32_t>(in, "DdpgAgent act_dim", act_dim_);
  const std::string noise = in.readString();
  if (noise != config_.noise)
    in.fail("DdpgAgent noise is '" + noise.substr(0, 64) + "' in the data, '" + config_.noise + "' in this agent");
  detail::readExpected<uint8_t>(in, "DdpgAgent normalize_observations", config_.normalize_observations ? 1 : 0);
  const auto steps = in.read<uint64_t>();
  const auto updates = in.read<uint64_t>();
  const auto adaptations = in.read<uint64_t>();
  Rng rng;
  in.readRng(rng);

  // Everything goes into copies first; nothing of this agent changes until all of it has been read.
  nn::Mlp<float> actor(actor_.config()), critic(critic_.config()), actor_target(actor_.config()),
      critic_target(critic_.config()), perturbed(actor_.config());
  actor.load(in);
  critic.load(in);
  actor_target.load(in);
  critic_target.load(in);
  perturbed.load(in);
  nn::Adam<float> actor_adam = actor_adam_;
  nn::Adam<float> critic_adam = critic_adam_;
  actor_adam.load(in);
  critic_adam.load(in);
  const bool has_noise = in.read<uint8_t>() != 0;
  if (has_noise != static_cast<bool>(action_noise_))
    in.fail(std::string("DdpgAgent action noise is ") + (has_noise ? "present" : "absent") + " in the data, " +
            (action_noise_ ? "present" : "absent") + " in this agent");
  std::unique_ptr<ActionNoise> action_noise = makeActionNoise(0);
  if (action_noise)
    action_noise->load(in);
  AdaptiveParamNoise param_noise = param_noise_;
  param_noise.load(in);
  RunningMeanStd obs_rms = obs_rms_;
  obs_rms.load(in);
  const auto q_loss = in.read<double>();
  const auto actor_loss = in.read<double>();
  const auto q_values = in.read<double>();
  const auto distance = in.read<double>();
  nn::Mlp<float> critic2(critic_.config()), critic2_target(critic_.config());
  nn::Adam<float> critic2_adam = critic2_adam_;
  double q2_loss = 0.0;
  Rng target_rng = target_rng_;
  if (version >= 2)
  {
    detail::readExpected<uint8_t>(in, "DdpgAgent twin_critics", config_.twin_critics ? 1 : 0);
    if (config_.twin_critics)
    {
      critic2.load(in);
      critic2_target.load(in);
      critic2_adam.load(in);
      q2_loss = in.read<double>();
    }
    in.readRng(target_rng);
  }
  double diagnostics[4];
  std::fill(std::begin(diagnostics), std::end(diagnostics), std::numeric_limits<double>::quiet_NaN());
  if (version >= 3)
    for (double& d : diagnostics)
      d = in.read<double>();
  replay_.load(in);

  // commit (nothing below throws)
  steps_observed_ = steps;
  updates_ = updates;
  adaptations_ = adaptations;
  rng_ = rng;
  actor_.copyFrom(actor);
  critic_.copyFrom(critic);
  actor_target_.copyFrom(actor_target);
  critic_target_.copyFrom(critic_target);
  if (config_.twin_critics)
  {
    critic2_.copyFrom(critic2);
    critic2_target_.copyFrom(critic2_target);
    critic2_adam_ = std::move(critic2_adam);
    q2_loss_ = q2_loss;
  }
  target_rng_ = target_rng;
  perturbed_actor_.copyFrom(perturbed);
  actor_adam_ = std::move(actor_adam);
  critic_adam_ = std::move(critic_adam);
  // The step sizes are this agent's config, not the checkpoint's: a resumed run may change them
  // (`--resume CKPT --set agent.actor_lr=...`). Adam's moments and step count are the checkpoint's.
  actor_adam_.setLearningRate(config_.actor_lr);
  critic_adam_.setLearningRate(config_.critic_lr);
  critic2_adam_.setLearningRate(config_.critic_lr);
  action_noise_ = std::move(action_noise);
  param_noise_ = param_noise;
  obs_rms_ = obs_rms;
  refreshNormalizer();
  q_loss_ = q_loss;
  actor_loss_ = actor_loss;
  q_values_ = q_values;
  param_noise_distance_ = distance;
  action_abs_mean_ = diagnostics[0];
  action_saturation_ = diagnostics[1];
  action_bias_ = diagnostics[2];
  dq_da_abs_mean_ = diagnostics[3];
}

}  // namespace rl
}  // namespace snake_rl
