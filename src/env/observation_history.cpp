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
/// The stack's space: the inner observation's non-privileged entries k + 1 times, the actions k times, then the
/// inner privileged tail once (the current one).
Space stackedSpace(const Space& obs, const Space& act, int k)
{
  const Eigen::Index p = obs.privileged;
  const Eigen::Index n = obs.dim() - p;
  const Eigen::Index m = act.dim();
  Eigen::VectorXd low((k + 1) * n + k * m + p);
  Eigen::VectorXd high(low.size());
  for (int i = 0; i <= k; ++i)
  {
    low.segment(i * n, n) = obs.low.head(n);
    high.segment(i * n, n) = obs.high.head(n);
  }
  for (int i = 0; i < k; ++i)
  {
    low.segment((k + 1) * n + i * m, m) = act.low;
    high.segment((k + 1) * n + i * m, m) = act.high;
  }
  low.tail(p) = obs.low.tail(p);
  high.tail(p) = obs.high.tail(p);
  Space s = Space::box(low, high);
  s.privileged = static_cast<int>(p);
  return s;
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
    privileged_(requireBoxes(*inner_).privileged),
    history_(k, inner_->observationSpace().dim() - privileged_, inner_->actionSpace().dim()),
    observation_space_(stackedSpace(inner_->observationSpace(), inner_->actionSpace(), k))
{
}

Eigen::VectorXd HistoryObservation::withTail(const Eigen::VectorXd& inner_observation) const
{
  if (privileged_ == 0)
    return history_.stacked();
  Eigen::VectorXd out(observation_space_.dim());
  out << history_.stacked(), inner_observation.tail(privileged_);
  return out;
}

Eigen::VectorXd HistoryObservation::reset(std::optional<uint64_t> seed)
{
  const Eigen::VectorXd obs = inner_->reset(seed);
  history_.reset(obs.head(obs.size() - privileged_));
  return withTail(obs);
}

StepResult HistoryObservation::stack(StepResult result, const Eigen::VectorXd& action)
{
  const Eigen::Index n = result.observation.size() - privileged_;
  if (result.interrupted)
    history_.reset(result.observation.head(n));  // a new episode's first state (a sim that came back)
  else
    history_.push(action, result.observation.head(n));
  result.observation = withTail(result.observation);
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
