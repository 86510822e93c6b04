// Helpers shared by the DQN tests: small configs and spaces, agent byte snapshots, and a CartPole driver.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <limits>
#include <string>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/cart_pole.h"
#include "snake_rl/env/env.h"
#include "snake_rl/rl/dqn_agent.h"

namespace snake_rl::rl::test
{
inline env::Space boxSpace(int dim)
{
  const double inf = std::numeric_limits<double>::infinity();
  return env::Space::box(Eigen::VectorXd::Constant(dim, -inf), Eigen::VectorXd::Constant(dim, inf));
}

/// A linear Q (no hidden layer), no extensions, no automatic updates: the tests drive every step by hand.
inline DqnConfig tinyConfig()
{
  DqnConfig c;
  c.hidden_sizes = {};
  c.double_dqn = false;
  c.dueling = false;
  c.prioritized = false;
  c.learning_starts = 1000000;
  c.batch_size = 8;
  c.buffer_size = 256;
  return c;
}

/// A CartPole-sized config that trains from the start, with every extension on.
inline DqnConfig smallTrainingConfig()
{
  DqnConfig c;
  c.hidden_sizes = {16, 16};
  c.buffer_size = 2000;
  c.learning_starts = 50;
  c.batch_size = 16;
  c.target_update_interval = 40;
  c.epsilon_decay_steps = 300;
  c.double_dqn = true;
  c.dueling = true;
  c.prioritized = true;
  return c;
}

inline std::string agentBytes(const Agent& agent, bool include_replay = true)
{
  BinaryWriter w;
  agent.save(w, SaveOptions{include_replay});
  return w.release();
}

template <typename Network>
std::string networkBytes(const Network& net)
{
  BinaryWriter w;
  net.save(w);
  return w.release();
}

/// Drives `agent` on CartPole-v0 (own env, seeded) for `steps` training steps, the way the Trainer does.
class CartPoleDriver
{
public:
  explicit CartPoleDriver(uint64_t seed) : env_(env::makeCartPoleV0(seed)) { obs_ = env_->reset(seed); }

  void run(Agent& agent, int steps)
  {
    for (int i = 0; i < steps; ++i)
      step(agent);
  }

  Eigen::VectorXd step(Agent& agent)
  {
    Eigen::VectorXd action = agent.act(obs_);
    env::StepResult r = env_->step(action);
    agent.observe(rl::singleEnvStep(obs_, action, r.reward, r.observation, r.terminated, r.truncated));
    obs_ = (r.terminated || r.truncated) ? env_->reset() : r.observation;
    return action;
  }

  const Eigen::VectorXd& obs() const { return obs_; }

private:
  env::EnvPtr env_;
  Eigen::VectorXd obs_;
};

}  // namespace snake_rl::rl::test
