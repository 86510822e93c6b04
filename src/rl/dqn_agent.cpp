// DQN: epsilon-greedy acting, the TD update (plain / double targets, uniform / prioritized replay)
// and bit-exact checkpoints.
#include "snake_rl/rl/dqn_agent.h"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/common/state_archive.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/parameters.h"

namespace snake_rl::rl
{
namespace
{
constexpr char kTag[] = "dqn";
constexpr uint32_t kVersion = 1;

const DqnConfig& validated(const DqnConfig& c)
{
  c.validate();
  return c;
}

int checkedObsDim(const env::Space& observation_space)
{
  if (observation_space.isDiscrete() || observation_space.dim() <= 0)
    throw InvalidArgument("DqnAgent: the observation space must be a non-empty Box");
  return observation_space.dim();
}

int checkedActions(const env::Space& action_space)
{
  if (!action_space.isDiscrete())
    throw InvalidArgument("DqnAgent: the action space must be Discrete, got a Box of " +
                          std::to_string(action_space.dim()) +
                          " dims; wrap a continuous env in env::DiscretizeAction (env_options.discretize_bins)");
  if (action_space.n < 1)
    throw InvalidArgument("DqnAgent: the action space has no actions");
  return action_space.n;
}

}  // namespace

// ---- construction ----

DqnAgent::DqnAgent(const DqnConfig& config, const env::Space& observation_space, const env::Space& action_space,
                   uint64_t seed)
  : PerEnvAgent(1),
    config_(validated(config)),
    obs_dim_(checkedObsDim(observation_space)),
    num_actions_(checkedActions(action_space)),
    s_(initialState(config_, obs_dim_, num_actions_, seed))
{
  Rng init_rng(streamSeed(seed, 0));
  s_.online.initialize(dqnInit(config_), init_rng);
  s_.target.copyFrom(s_.online);

  const uint64_t replay_seed = streamSeed(seed, 1);
  if (config_.prioritized)
  {
    PrioritizedReplayConfig p;
    p.alpha = config_.prioritized_alpha;
    p.beta0 = config_.prioritized_beta0;
    p.beta_steps = config_.prioritized_beta_steps;
    p.epsilon = config_.prioritized_epsilon;
    auto buffer = std::make_unique<PrioritizedReplayBuffer>(config_.buffer_size, obs_dim_, 1, replay_seed, p);
    prioritized_ = buffer.get();
    replay_ = std::move(buffer);
  }
  else
  {
    replay_ = std::make_unique<ReplayBuffer>(config_.buffer_size, obs_dim_, 1, replay_seed);
  }

  obs_f_.setZero(obs_dim_, 1);
  next_obs_f_.setZero(obs_dim_);
  action_f_.setZero(1);
}

// ---- acting ----

double DqnAgent::epsilonAt(uint64_t step) const
{
  if (config_.epsilon_decay_steps == 0 || step >= config_.epsilon_decay_steps)
    return config_.epsilon_end;
  const double fraction = static_cast<double>(step) / static_cast<double>(config_.epsilon_decay_steps);
  return config_.epsilon_start + fraction * (config_.epsilon_end - config_.epsilon_start);
}

Eigen::VectorXd DqnAgent::qValues(const Eigen::VectorXd& obs)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("DqnAgent: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  obs_f_.col(0) = obs.cast<float>();
  return s_.online.forward(obs_f_).col(0).cast<double>();
}

int DqnAgent::greedyAction(const Eigen::Ref<const Eigen::VectorXd>& obs)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("DqnAgent::act: observation has " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  obs_f_.col(0) = obs.cast<float>();
  const auto q = s_.online.forward(obs_f_);
  Eigen::Index best = 0;
  q.col(0).maxCoeff(&best);  // first maximum: ties go to the lowest index
  return static_cast<int>(best);
}

void DqnAgent::actOne(const Column& obs, bool explore, bool /*training*/, ColumnOut action_out)
{
  int action = 0;
  if (explore)
  {
    // Always one uniform draw, plus one index draw when exploring: a fixed pattern per step, so a run with the
    // same seed draws the same numbers whatever the network says.
    if (uniform01(s_.rng) < epsilon())
      action = static_cast<int>(uniformIndex(s_.rng, static_cast<uint64_t>(num_actions_)));
    else
      action = greedyAction(obs);
  }
  else
  {
    action = greedyAction(obs);
  }
  action_out(0) = static_cast<double>(action);
}

// ---- learning ----

void DqnAgent::observeOne(const Column& obs, const Column& action, double reward, const Column& next_obs,
                          bool terminated, bool truncated)
{
  if (obs.size() != obs_dim_ || next_obs.size() != obs_dim_)
    throw ShapeError("DqnAgent::observe: observations have " + std::to_string(obs.size()) + " and " +
                     std::to_string(next_obs.size()) + " entries, expected " + std::to_string(obs_dim_));
  if (action.size() != 1 || !(action(0) >= 0.0 && action(0) < num_actions_) || action(0) != std::floor(action(0)))
    throw InvalidArgument("DqnAgent::observe: action must be one index in [0, " + std::to_string(num_actions_) + ")");
  obs_f_.col(0) = obs.cast<float>();
  next_obs_f_ = next_obs.cast<float>();
  action_f_(0) = static_cast<float>(action(0));
  replay_->add(obs_f_.col(0), action_f_, static_cast<float>(reward), next_obs_f_, terminated, truncated);
  ++s_.steps;

  if (s_.steps >= config_.learning_starts && s_.steps % static_cast<uint64_t>(config_.train_frequency) == 0)
    for (int k = 0; k < config_.gradient_steps; ++k)
      update();
  if (s_.steps >= config_.learning_starts && s_.steps % config_.target_update_interval == 0)
  {
    if (config_.tau >= 1.0)
      s_.target.copyFrom(s_.online);
    else
      s_.target.softUpdateFrom(s_.online, static_cast<float>(config_.tau));
  }
}

void DqnAgent::computeTargets(const Batch& batch, Eigen::VectorXf& targets)
{
  dqnTargets(s_.online, s_.target, batch, static_cast<float>(config_.gamma), config_.double_dqn, q_next_, targets);
}

void DqnAgent::update()
{
  if (prioritized_ != nullptr)
    prioritized_->setBeta(prioritized_->betaAt(s_.steps));
  replay_->sample(static_cast<size_t>(config_.batch_size), batch_);
  computeTargets(batch_, targets_);
  const float loss = dqnLoss(config_, s_.online.forward(batch_.obs), batch_, targets_, loss_work_, grad_q_);

  s_.online.zeroGrad();
  s_.online.backward(grad_q_, nn::Grads::Params);
  if (config_.max_grad_norm > 0.0)
    nn::clipGradNorm(s_.online.grads(), static_cast<float>(config_.max_grad_norm));
  s_.adam.step(s_.online);
  ++s_.updates;

  td_errors_ = loss_work_.q_taken.row(0).transpose() - targets_;
  if (prioritized_ != nullptr)
    prioritized_->updatePriorities(batch_.indices, td_errors_);
  s_.last_loss = loss;
  s_.last_q_mean = static_cast<double>(loss_work_.q_taken.mean());
}

Metrics DqnAgent::metrics() const
{
  Metrics m;
  if (s_.updates == 0)
    return m;
  m["losses/q_loss"] = s_.last_loss;
  m["losses/q_values"] = s_.last_q_mean;
  m["charts/epsilon"] = epsilon();
  m["charts/updates"] = static_cast<double>(s_.updates);
  if (prioritized_ != nullptr)
    m["charts/beta"] = prioritized_->beta();
  return m;
}

// ---- checkpoints ----

DqnAgent::State DqnAgent::initialState(const DqnConfig& config, int obs_dim, int num_actions, uint64_t seed)
{
  nn::Mlp<float> online(dqnNetwork(config, obs_dim, num_actions));
  nn::Mlp<float> target(online);
  nn::Adam<float> adam(online.numParams(), nn::AdamConfig{config.learning_rate, 0.9, 0.999, config.adam_epsilon});
  return State{std::move(online), std::move(target), std::move(adam), Rng(streamSeed(seed, 2))};
}

template <typename S, typename Archive>
void DqnAgent::visitState(S& s, Archive& a) const
{
  a.expect("obs_dim", static_cast<int32_t>(obs_dim_));
  a.expect("num_actions", static_cast<int32_t>(num_actions_));
  a.expect("prioritized", config_.prioritized);
  a.tag("networks");
  a(s.online);
  a(s.target);
  a.tag("optimizer");
  a(s.adam);
  a.tag("state");
  a(s.rng);
  a(s.steps);
  a(s.updates);
  a(s.last_loss);
  a(s.last_q_mean);
}

void DqnAgent::save(BinaryWriter& out, const SaveOptions& options) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  StateWriter writer(out, "dqn agent", kVersion);
  visitState(s_, writer);
  out.writeTag("replay");
  replay_->save(out, options.include_replay);
}

void DqnAgent::load(BinaryReader& in)
{
  in.expectTag(kTag);
  const auto version = in.read<uint32_t>();
  if (version != kVersion)
    in.fail("dqn checkpoint version " + std::to_string(version) + ", expected " + std::to_string(kVersion));
  // Into a copy first; the replay buffer (itself all-or-nothing) comes last, so a failure at any point leaves
  // this agent as it was.
  State loaded = s_;
  StateReader reader(in, "dqn agent", version);
  visitState(loaded, reader);
  in.expectTag("replay");
  replay_->load(in);
  s_ = std::move(loaded);
  // The step size is this agent's config, not the checkpoint's: a resumed run may change it.
  s_.adam.setLearningRate(config_.learning_rate);
}

}  // namespace snake_rl::rl
