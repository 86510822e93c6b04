// The last k observations and actions, stacked for the policy.
#include "snake_rl/env/observation_history.h"

#include <string>
#include <utility>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl::env
{
namespace
{
constexpr const char* kStateTag = "snake_rl.env.ObservationHistory/1";
}  // namespace

ObservationHistory::ObservationHistory(int k, int obs_dim, int act_dim) : k_(k), obs_dim_(obs_dim), act_dim_(act_dim)
{
  if (k < 1 || k > kMaxLength)
    throw InvalidArgument("observation history: the length must lie in [1, " + std::to_string(kMaxLength) + "], got " +
                          std::to_string(k));
  if (obs_dim < 1 || act_dim < 1)
    throw InvalidArgument("observation history: observation and action dims must be positive");
  reset(Eigen::VectorXd::Zero(obs_dim));
}

void ObservationHistory::reset(const Eigen::VectorXd& obs)
{
  if (obs.size() != obs_dim_)
    throw ShapeError("observation history: an observation of " + std::to_string(obs.size()) + " entries, expected " +
                     std::to_string(obs_dim_));
  observations_.assign(static_cast<size_t>(k_) + 1, obs);
  actions_.assign(static_cast<size_t>(k_), Eigen::VectorXd::Zero(act_dim_));
}

void ObservationHistory::push(const Eigen::VectorXd& action, const Eigen::VectorXd& obs)
{
  if (obs.size() != obs_dim_ || action.size() != act_dim_)
    throw ShapeError("observation history: an observation of " + std::to_string(obs.size()) + " and an action of " +
                     std::to_string(action.size()) + " entries, expected " + std::to_string(obs_dim_) + " and " +
                     std::to_string(act_dim_));
  observations_.pop_back();
  observations_.push_front(obs);
  actions_.pop_back();
  actions_.push_front(action);
}

Eigen::VectorXd ObservationHistory::stacked() const
{
  Eigen::VectorXd out(size());
  Eigen::Index at = 0;
  for (const Eigen::VectorXd& o : observations_)
  {
    out.segment(at, obs_dim_) = o;
    at += obs_dim_;
  }
  for (const Eigen::VectorXd& a : actions_)
  {
    out.segment(at, act_dim_) = a;
    at += act_dim_;
  }
  return out;
}

void ObservationHistory::save(BinaryWriter& out) const
{
  out.writeTag(kStateTag);
  out.write<int32_t>(k_);
  out.writeMatrix(stacked());
}

void ObservationHistory::load(BinaryReader& in)
{
  in.expectTag(kStateTag);
  const auto k = in.read<int32_t>();
  if (k != k_)
    in.fail("observation history of length " + std::to_string(k) + ", this env keeps " + std::to_string(k_) +
            " (env_options.history)");
  Eigen::VectorXd s(size());
  in.readMatrix(s);
  std::deque<Eigen::VectorXd> observations;
  std::deque<Eigen::VectorXd> actions;
  Eigen::Index at = 0;
  for (int i = 0; i <= k_; ++i, at += obs_dim_)
    observations.emplace_back(s.segment(at, obs_dim_));
  for (int i = 0; i < k_; ++i, at += act_dim_)
    actions.emplace_back(s.segment(at, act_dim_));
  observations_ = std::move(observations);
  actions_ = std::move(actions);
}

namespace
{
Space stackedSpace(const Space& obs, const Space& act, int k)
{
  const Eigen::Index n = obs.dim();
  const Eigen::Index m = act.dim();
  Eigen::VectorXd low((k + 1) * n + k * m);
  Eigen::VectorXd high(low.size());
  for (int i = 0; i <= k; ++i)
  {
    low.segment(i * n, n) = obs.low;
    high.segment(i * n, n) = obs.high;
  }
  for (int i = 0; i < k; ++i)
  {
    low.segment((k + 1) * n + i * m, m) = act.low;
    high.segment((k + 1) * n + i * m, m) = act.high;
  }
  return Space::box(low, high);
}

const Space& requireBoxes(const Env& env)
{
  if (env.actionSpace().isDiscrete() || env.observationSpace().isDiscrete())
    throw InvalidArgument(env.name() + ": an observation history needs box observation and action spaces");
  return env.observationSpace();
}
}  // namespace

HistoryObservation::HistoryObservation(EnvPtr inner, int k)
  : Wrapper(std::move(inner)),
    history_(k, requireBoxes(*inner_).dim(), inner_->actionSpace().dim()),
    observation_space_(stackedSpace(inner_->observationSpace(), inner_->actionSpace(), k))
{
}

Eigen::VectorXd HistoryObservation::reset(std::optional<uint64_t> seed)
{
  history_.reset(inner_->reset(seed));
  return history_.stacked();
}

StepResult HistoryObservation::stack(StepResult result, const Eigen::VectorXd& action)
{
  if (result.interrupted)
    history_.reset(result.observation);  // a new episode's first state (a sim that came back)
  else
    history_.push(action, result.observation);
  result.observation = history_.stacked();
  return result;
}

StepResult HistoryObservation::step(const Eigen::VectorXd& action)
{
  return stack(inner_->step(action), action);
}

bool HistoryObservation::beginStep(const Eigen::VectorXd& action)
{
  if (!inner_->beginStep(action))
    return false;
  begun_action_ = action;
  return true;
}

StepResult HistoryObservation::endStep()
{
  return stack(inner_->endStep(), begun_action_);
}

void HistoryObservation::saveState(BinaryWriter& out) const
{
  history_.save(out);
  inner_->saveState(out);
}

void HistoryObservation::loadState(BinaryReader& in)
{
  // The inner env loads all-or-nothing; the stack is put back if it refuses.
  ObservationHistory before = history_;
  history_.load(in);
  try
  {
    inner_->loadState(in);
  }
  catch (...)
  {
    history_ = std::move(before);
    throw;
  }
}

}  // namespace snake_rl::env
