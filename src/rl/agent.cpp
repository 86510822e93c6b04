// The Agent interface's shared pieces: the parallel-env bound, one-env steps, and PerEnvAgent's column loop.
#include "snake_rl/rl/agent.h"

#include "snake_rl/common/error.h"

namespace snake_rl::rl
{
void ParallelStep::setSingle(const Eigen::Ref<const Eigen::VectorXd>& obs_in,
                             const Eigen::Ref<const Eigen::VectorXd>& action, double reward,
                             const Eigen::Ref<const Eigen::VectorXd>& next_obs_in, bool terminated_in,
                             bool truncated_in)
{
  obs = obs_in;
  actions = action;
  rewards.resize(1);
  rewards[0] = reward;
  next_obs = next_obs_in;
  terminated.assign(1, terminated_in ? 1 : 0);
  truncated.assign(1, truncated_in ? 1 : 0);
  interrupted.assign(1, 0);
}

void ParallelStep::checkShape(int n, int obs_dim, int act_dim, const std::string& who) const
{
  const auto entries = [n](const std::vector<uint8_t>& v) { return static_cast<int>(v.size()) == n; };
  if (obs.rows() != obs_dim || obs.cols() != n || actions.rows() != act_dim || actions.cols() != n ||
      rewards.size() != n || next_obs.rows() != obs_dim || next_obs.cols() != n || !entries(terminated) ||
      !entries(truncated) || !entries(interrupted))
    throw ShapeError(who + ": the step's shapes do not match " + std::to_string(n) + " envs (obs " +
                     std::to_string(obs.rows()) + "x" + std::to_string(obs.cols()) + ", actions " +
                     std::to_string(actions.rows()) + "x" + std::to_string(actions.cols()) + "; expected " +
                     std::to_string(obs_dim) + " and " + std::to_string(act_dim) + " rows)");
}

ParallelStep singleEnvStep(const Eigen::VectorXd& obs, const Eigen::VectorXd& action, double reward,
                           const Eigen::VectorXd& next_obs, bool terminated, bool truncated)
{
  ParallelStep step;
  step.setSingle(obs, action, reward, next_obs, terminated, truncated);
  return step;
}

void Agent::setParallelEnvs(int n)
{
  if (n < 1 || n > maxParallelEnvs())
    throw ConfigError("trainer.num_envs: the " + algorithm() + " agent learns from 1" +
                      (maxParallelEnvs() > 1 ? " to " + std::to_string(maxParallelEnvs()) : std::string()) +
                      " envs at once, got " + std::to_string(n));
  parallel_envs_ = n;
}

Eigen::MatrixXd PerEnvAgent::actColumns(const Eigen::MatrixXd& obs, bool explore, bool training)
{
  Eigen::MatrixXd actions(action_rows_, obs.cols());
  for (Eigen::Index i = 0; i < obs.cols(); ++i)
    actOne(obs.col(i), explore, training, actions.col(i));
  return actions;
}

Eigen::MatrixXd PerEnvAgent::act(const Eigen::MatrixXd& obs)
{
  if (obs.cols() != parallelEnvs())
    throw ShapeError(algorithm() + " act: " + std::to_string(obs.cols()) + " observation columns for " +
                     std::to_string(parallelEnvs()) + " envs");
  return actColumns(obs, true, true);
}

Eigen::MatrixXd PerEnvAgent::predict(const Eigen::MatrixXd& obs, bool explore)
{
  return actColumns(obs, explore, false);
}

void PerEnvAgent::observe(const ParallelStep& step)
{
  const int n = step.size();
  if (n != parallelEnvs())
    throw ShapeError(algorithm() + " observe: a step of " + std::to_string(n) + " envs for " +
                     std::to_string(parallelEnvs()));
  step.checkShape(n, static_cast<int>(step.obs.rows()), action_rows_, algorithm() + " observe");
  for (int i = 0; i < n; ++i)
  {
    if (step.interrupted[static_cast<size_t>(i)])
      continue;
    observeOne(step.obs.col(i), step.actions.col(i), step.rewards[i], step.next_obs.col(i),
               step.terminated[static_cast<size_t>(i)] != 0, step.truncated[static_cast<size_t>(i)] != 0);
  }
}

}  // namespace snake_rl::rl
