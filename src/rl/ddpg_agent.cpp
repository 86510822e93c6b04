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
#include "snake_rl/common/state_archive.h"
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
  : PerEnvAgent(boxDim(action_space, "action")),
    config_(validated(config)),
    obs_dim_(boxDim(observation_space, "observation")),
    act_dim_(boxDim(action_space, "action")),
    activation_(nn::parseActivation(config_.activation)),
    use_param_noise_(config_.noise == "param"),
    s_(initialState(config_, obs_dim_, act_dim_, activation_, seed)),
    adaptive_actor_(s_.actor.config()),
    replay_(static_cast<size_t>(config_.buffer_size), obs_dim_, act_dim_, streamSeed(seed, kReplayStream)),
    action_noise_(makeActionNoise(streamSeed(seed, kActionNoiseStream)))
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
  for (nn::Mlp<float>* net : {&s_.actor, &s_.critic})
  {
    net->initialize(init, init_rng);
    initDdpgFinalLayer(net->layer(net->numLayers() - 1), config_.final_layer_init, init_rng);
  }
  // The twin is drawn after both, so plain DDPG's initial weights do not depend on the option.
  if (config_.twin_critics)
  {
    s_.critic2.initialize(init, init_rng);
    initDdpgFinalLayer(s_.critic2.layer(s_.critic2.numLayers() - 1), config_.final_layer_init, init_rng);
  }
  s_.actor_target.copyFrom(s_.actor);
  s_.critic_target.copyFrom(s_.critic);
  s_.critic2_target.copyFrom(s_.critic2);
  s_.perturbed_actor.copyFrom(s_.actor);
  adaptive_actor_.copyFrom(s_.actor);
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
  return use_param_noise_ ? s_.param_noise.current() : 0.0;
}

// ---- observation normalization ----

void DdpgAgent::refreshNormalizer()
{
  if (!config_.normalize_observations)
    return;
  norm_mean_ = s_.obs_rms.mean().cast<float>();
  norm_inv_std_ = (s_.obs_rms.var().array() + kNormEpsilon).rsqrt().matrix().cast<float>();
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

void DdpgAgent::actOne(const Column& obs, bool explore, bool /*training*/, ColumnOut action)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("DdpgAgent::act: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  if (!obs.allFinite())
    throw InvalidArgument("DdpgAgent::act: observation is not finite");
  if (explore && s_.steps_observed < config_.random_steps)
  {
    for (int i = 0; i < act_dim_; ++i)
      action(i) = action_low_(i) + 2.0 * action_scale_(i) * uniform01(s_.rng);
    return;
  }
  obs1_.col(0) = obs.cast<float>();
  normalizeInto(obs1_, obs1_n_);
  const bool perturbed = explore && use_param_noise_;
  const auto a = (perturbed ? s_.perturbed_actor : s_.actor).forward(obs1_n_);  // (act_dim x 1) in [-1, 1]
  const Eigen::VectorXd* noise = explore && action_noise_ ? &action_noise_->sample() : nullptr;
  for (int i = 0; i < act_dim_; ++i)
  {
    double u = static_cast<double>(a(i, 0));
    if (noise != nullptr)
      u += (*noise)(i);
    u = std::clamp(u, -1.0, 1.0);
    action(i) = action_center_(i) + action_scale_(i) * u;
  }
}

void DdpgAgent::episodeStart(int /*env*/)
{
  if (action_noise_)
    action_noise_->reset();
  if (use_param_noise_)
    perturbActor();
}

void DdpgAgent::perturbActor()
{
  s_.param_noise.perturb(s_.actor.params(), s_.perturbed_actor.params());
}

// ---- learning ----

void DdpgAgent::observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs,
                           bool terminated, bool truncated)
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
  ++s_.steps_observed;

  if (config_.normalize_observations)
  {
    s_.obs_rms.update(obs);
    refreshNormalizer();
  }

  if (use_param_noise_)
  {
    if (config_.param_noise_reperturb_every > 0 &&
        s_.steps_observed % static_cast<uint64_t>(config_.param_noise_reperturb_every) == 0)
      perturbActor();
    if (s_.steps_observed % static_cast<uint64_t>(config_.param_noise_adapt_every) == 0 &&
        replay_.size() >= static_cast<size_t>(config_.batch_size))
      adaptParamNoise();
  }

  if (s_.steps_observed >= config_.learning_starts && replay_.size() >= static_cast<size_t>(config_.batch_size) &&
      s_.steps_observed % static_cast<uint64_t>(config_.train_frequency) == 0)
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
  next_actions_ = s_.actor_target.forward(next_obs_n_);  // (act_dim x B) in [-1, 1]
  // TD3's target policy smoothing: the target values a small neighbourhood of mu'(s'), not one point of a
  // critic the actor may have learned to exploit.
  if (config_.target_noise > 0.0)
    smoothTargetActions(next_actions_, config_.target_noise, config_.target_noise_clip, s_.target_rng);
  // Q'_1(s', a') into q_next_ and, with twin critics, Q'_2(s', a') into q_next2_: on two threads if there are.
  forEachCritic(
      [this](size_t k)
      {
        (k == 0 ? q_next_ : q_next2_) =
            (k == 0 ? s_.critic_target : s_.critic2_target).forward(next_obs_n_, next_actions_);
      });
  if (config_.twin_critics)
    q_next_ = q_next_.cwiseMin(q_next2_);  // clipped double Q
  ddpgCriticTargets(batch.rewards, batch.terminated, q_next_, config_.reward_scale, config_.gamma, targets);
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
          s_.q_loss = ddpgCriticStep(config_, s_.critic, s_.critic_adam, obs_n_, shared->actions, targets_,
                                     &s_.q_values, q_grad_);
        else
          s_.q2_loss = ddpgCriticStep(config_, s_.critic2, s_.critic2_adam, obs_n_, shared->actions, targets_, nullptr,
                                      q_grad2_);
      });
  ++s_.updates;
  if (s_.updates % static_cast<uint64_t>(config_.policy_delay) != 0)
    return;

  // actor: ascend Q_1(s, mu(s)) through the freshly updated critic
  s_.actor_loss = ddpgActorLossAndGrad(s_.actor, s_.critic, obs_n_, q_grad_);
  {
    const auto mu = s_.actor.output();
    s_.action_abs_mean = mu.cwiseAbs().cast<double>().mean();
    s_.action_saturation = (mu.array().abs() > 0.99f).cast<double>().mean();
    s_.action_bias = mu.cast<double>().rowwise().mean().cwiseAbs().maxCoeff();
    // sideInputGrad() is d(-mean Q)/da: -dQ/da / B per column.
    s_.dq_da_abs_mean = s_.critic.sideInputGrad().cwiseAbs().cast<double>().mean() * static_cast<double>(b);
  }
  if (config_.max_grad_norm > 0.0)
    nn::clipGradNorm(s_.actor.grads(), static_cast<float>(config_.max_grad_norm));
  s_.actor_adam.step(s_.actor);

  const auto tau = static_cast<float>(config_.tau);
  s_.actor_target.softUpdateFrom(s_.actor, tau);
  s_.critic_target.softUpdateFrom(s_.critic, tau);
  if (config_.twin_critics)
    s_.critic2_target.softUpdateFrom(s_.critic2, tau);
}

double DdpgAgent::actorLoss(const Eigen::MatrixXf& obs, Eigen::VectorXf* grad)
{
  if (obs.rows() != obs_dim_ || obs.cols() == 0)
    throw ShapeError("DdpgAgent::actorLoss: observations are " + std::to_string(obs.rows()) + "x" +
                     std::to_string(obs.cols()) + ", expected " + std::to_string(obs_dim_) + " rows");
  saved_grads_ = s_.actor.grads();
  Eigen::MatrixXf obs_n;
  normalizeInto(obs, obs_n);
  const double loss = ddpgActorLossAndGrad(s_.actor, s_.critic, obs_n, q_grad_);
  if (grad != nullptr)
    *grad = s_.actor.grads();
  s_.actor.grads() = saved_grads_;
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
  s_.param_noise.perturb(s_.actor.params(), adaptive_actor_.params());
  actions_a_ = s_.actor.forward(obs_n_);
  const double distance = actionSpaceDistance(actions_a_, adaptive_actor_.forward(obs_n_));
  s_.param_noise.adapt(distance);
  s_.param_noise_distance = distance;
  ++s_.adaptations;
  return distance;
}

Metrics DdpgAgent::metrics() const
{
  Metrics m;
  if (s_.updates > 0)
  {
    m["losses/q_loss"] = s_.q_loss;
    m["losses/actor_loss"] = s_.actor_loss;
    m["losses/q_values"] = s_.q_values;
    if (std::isfinite(s_.action_abs_mean))
    {
      m["charts/action_abs_mean"] = s_.action_abs_mean;
      m["charts/action_saturation"] = s_.action_saturation;
      m["charts/action_bias"] = s_.action_bias;
      m["charts/dq_da_abs_mean"] = s_.dq_da_abs_mean;
    }
    if (config_.twin_critics)
      m["losses/q2_loss"] = s_.q2_loss;
  }
  if (use_param_noise_ && (s_.updates > 0 || s_.adaptations > 0))
  {
    m["charts/param_noise_stddev"] = s_.param_noise.current();
    if (s_.adaptations > 0)
      m["charts/param_noise_distance"] = s_.param_noise_distance;
  }
  return m;
}

DdpgAgent::State DdpgAgent::initialState(const DdpgConfig& config, int obs_dim, int act_dim, nn::Activation activation,
                                         uint64_t seed)
{
  nn::Mlp<float> actor(ddpgActorNetwork(config, obs_dim, act_dim, activation));
  nn::Mlp<float> critic(ddpgCriticNetwork(config, obs_dim, act_dim, activation));
  const nn::MlpConfig actor_config = actor.config();
  const nn::MlpConfig critic_config = critic.config();
  nn::Adam<float> actor_adam(actor.numParams(), nn::AdamConfig{config.actor_lr});
  nn::Adam<float> critic_adam(critic.numParams(), nn::AdamConfig{config.critic_lr});
  nn::Adam<float> critic2_adam(critic.numParams(), nn::AdamConfig{config.critic_lr});
  return State{std::move(actor),
               std::move(critic),
               nn::Mlp<float>(actor_config),
               nn::Mlp<float>(critic_config),
               nn::Mlp<float>(critic_config),
               nn::Mlp<float>(critic_config),
               nn::Mlp<float>(actor_config),
               std::move(actor_adam),
               std::move(critic_adam),
               std::move(critic2_adam),
               AdaptiveParamNoise(streamSeed(seed, kParamNoiseStream),
                                  AdaptiveParamNoiseConfig{config.param_noise_initial_stddev, config.param_noise_target,
                                                           config.param_noise_adoption}),
               RunningMeanStd(obs_dim),
               Rng(streamSeed(seed, kActStream)),
               Rng(streamSeed(seed, kTargetNoiseStream))};
}

// ---- serialization ----

template <typename S, typename Noise, typename Archive>
void DdpgAgent::visitState(S& s, Noise* noise, Archive& a) const
{
  a.expect("algorithm", algorithm());
  a.expect("obs_dim", static_cast<int32_t>(obs_dim_));
  a.expect("act_dim", static_cast<int32_t>(act_dim_));
  a.expect("noise", config_.noise);
  a.expect("normalize_observations", config_.normalize_observations);
  a(s.steps_observed);
  a(s.updates);
  a(s.adaptations);
  a(s.rng);
  a(s.actor);
  a(s.critic);
  a(s.actor_target);
  a(s.critic_target);
  a(s.perturbed_actor);
  a(s.actor_adam);
  a(s.critic_adam);
  a.expect("action noise", noise != nullptr);  // ou / gaussian: an object of its own, outside State
  if (noise)
    a(*noise);
  a(s.param_noise);
  a(s.obs_rms);
  a(s.q_loss);
  a(s.actor_loss);
  a(s.q_values);
  a(s.param_noise_distance);
  // version 2: the twin critic and the smoothing noise
  if (a.version() >= 2)
  {
    a.expect("twin_critics", config_.twin_critics);
    if (config_.twin_critics)
    {
      a(s.critic2);
      a(s.critic2_target);
      a(s.critic2_adam);
      a(s.q2_loss);
    }
    a(s.target_rng);
  }
  // version 3: the last actor step's diagnostics, so a resumed run reports what the original did; an older
  // checkpoint has none to report (NaN)
  if (a.version() >= 3)
  {
    a(s.action_abs_mean);
    a(s.action_saturation);
    a(s.action_bias);
    a(s.dq_da_abs_mean);
  }
  else if constexpr (Archive::kReading)
  {
    s.action_abs_mean = s.action_saturation = s.action_bias = s.dq_da_abs_mean =
        std::numeric_limits<double>::quiet_NaN();
  }
}

void DdpgAgent::save(BinaryWriter& out, const SaveOptions& options) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  StateWriter writer(out, "DdpgAgent", kVersion);
  visitState(s_, action_noise_.get(), writer);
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

  // Everything goes into copies first; nothing of this agent changes until all of it has been read.
  State loaded = s_;
  std::unique_ptr<ActionNoise> action_noise = makeActionNoise(0);
  StateReader reader(in, "DdpgAgent", version);
  visitState(loaded, action_noise.get(), reader);
  replay_.load(in);

  // commit (nothing below throws)
  s_ = std::move(loaded);
  // The step sizes are this agent's config, not the checkpoint's: a resumed run may change them
  // (`--resume CKPT --set agent.actor_lr=...`). Adam's moments and step count are the checkpoint's.
  s_.actor_adam.setLearningRate(config_.actor_lr);
  s_.critic_adam.setLearningRate(config_.critic_lr);
  s_.critic2_adam.setLearningRate(config_.critic_lr);
  action_noise_ = std::move(action_noise);
  refreshNormalizer();
}

}  // namespace rl
}  // namespace snake_rl
