// The Agent interface's default parallel-env path: act and observe column by column.
#include "snake_rl/rl/agent.h"

#include "snake_rl/common/error.h"

namespace snake_rl::rl
{
void Agent::setParallelEnvs(int n)
{
  if (n < 1 || n > maxParallelEnvs())
    throw ConfigError("trainer.num_envs: the " + algorithm() + " agent learns from 1" +
                      (maxParallelEnvs() > 1 ? " to " + std::to_string(maxParallelEnvs()) : std::string()) +
                      " envs at once, got " + std::to_string(n));
  parallel_envs_ = n;
}

Eigen::MatrixXd Agent::actParallel(const Eigen::MatrixXd& obs)
{
  if (obs.cols() != parallelEnvs())
    throw ShapeError("Agent::actParallel: " + std::to_string(obs.cols()) + " observation columns for " +
                     std::to_string(parallelEnvs()) + " envs");
  Eigen::MatrixXd actions;
  for (Eigen::Index i = 0; i < obs.cols(); ++i)
  {
    const Eigen::VectorXd a = act(obs.col(i), true);
    if (i == 0)
      actions.resize(a.size(), obs.cols());
    actions.col(i) = a;
  }
  return actions;
}

void Agent::observeParallel(const ParallelStep& step)
{
  const int n = step.size();
  if (n != parallelEnvs() || step.actions.cols() != n || step.rewards.size() != n || step.next_obs.cols() != n ||
      static_cast<int>(step.terminated.size()) != n || static_cast<int>(step.truncated.size()) != n ||
      static_cast<int>(step.interrupted.size()) != n)
    throw ShapeError("Agent::observeParallel: the step's columns do not match " + std::to_string(parallelEnvs()) +
                     " envs");
  for (int i = 0; i < n; ++i)
  {
    if (step.interrupted[static_cast<size_t>(i)])
      continue;  // nothing happened in that env: there is no transition to learn from
    observe(step.obs.col(i), step.actions.col(i), step.rewards[i], step.next_obs.col(i),
            step.terminated[static_cast<size_t>(i)] != 0, step.truncated[static_cast<size_t>(i)] != 0);
  }
}

void Agent::envEpisodeStart(int /*env*/)
{
  episodeStart();
}

}  // namespace snake_rl::rl
