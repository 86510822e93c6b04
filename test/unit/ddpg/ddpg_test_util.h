// Helpers shared by the DDPG tests: small configs, spaces, byte snapshots and a driver that runs an agent on
// Pendulum without the trainer.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>

#include "snake_rl/common/serialization.h"
#include "snake_rl/env/env.h"
#include "snake_rl/env/pendulum.h"
#include "snake_rl/rl/ddpg_agent.h"

namespace snake_rl::rl::test
{
/// A small, fast configuration: small networks and an early start, so a few hundred steps train.
inline DdpgConfig smallConfig(const std::string& noise = "ou")
{
  DdpgConfig c;
  c.actor_hidden = {16, 16};
  c.critic_hidden = {16, 16};
  c.buffer_size = 5000;
  c.learning_starts = 64;
  c.random_steps = 32;
  c.batch_size = 16;
  c.noise = noise;
  c.param_noise_adapt_every = 10;
  return c;
}

inline env::Space box(int dim, double low, double high)
{
  return env::Space::box(Eigen::VectorXd::Constant(dim, low), Eigen::VectorXd::Constant(dim, high));
}

inline env::Space pendulumObs()
{
  return env::Pendulum().observationSpace();
}
inline env::Space pendulumAct()
{
  return env::Pendulum().actionSpace();
}

inline std::string bytesOf(const DdpgAgent& agent, bool include_replay = true)
{
  BinaryWriter w;
  agent.save(w, SaveOptions{include_replay});
  return w.release();
}

/// Runs `steps` training steps of `agent` on `env` as the trainer does (episodeStart at each reset).
inline void drive(DdpgAgent& agent, env::Env& env, int steps, Eigen::VectorXd& obs, bool& need_reset)
{
  for (int t = 0; t < steps; ++t)
  {
    if (need_reset)
    {
      obs = env.reset();
      agent.episodeStart(0);
      need_reset = false;
    }
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    obs = r.observation;
    need_reset = r.terminated || r.truncated;
  }
}

inline void drive(DdpgAgent& agent, env::Env& env, int steps)
{
  Eigen::VectorXd obs;
  bool need_reset = true;
  drive(agent, env, steps, obs, need_reset);
}

}  // namespace snake_rl::rl::test
