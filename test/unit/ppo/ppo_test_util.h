// Shared helpers of the PPO tests: a tiny deterministic env with a learnable target, small configs, a driver
// loop and byte snapshots of an agent's state.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cstring>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/env/env.h"
#include "snake_rl/rl/ppo_agent.h"

namespace snake_rl::rl::test
{
/// Observations (3): a random point in [-1, 1]^2 and the step fraction; actions (2) in [-1, 1]; reward
/// -|a - point|^2. Episodes end after `length` steps, truncated or (with `terminate`) terminated.
class ToyEnv : public env::Env
{
public:
  explicit ToyEnv(int length = 10, bool terminate = false, uint64_t seed = 0)
    : length_(length), terminate_(terminate), rng_(seed)
  {
    obs_space_ = env::Space::box(Eigen::VectorXd::Constant(3, -1.0), Eigen::VectorXd::Constant(3, 1.0));
    act_space_ = env::Space::box(Eigen::VectorXd::Constant(2, -1.0), Eigen::VectorXd::Constant(2, 1.0));
  }

  std::string name() const override { return "toy"; }
  const env::Space& observationSpace() const override { return obs_space_; }
  const env::Space& actionSpace() const override { return act_space_; }

  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override
  {
    if (seed)
      rng_.seed(*seed);
    t_ = 0;
    draw();
    return observation();
  }

  env::StepResult step(const Eigen::VectorXd& action) override
  {
    env::StepResult r;
    r.reward = -(action - point_).squaredNorm();
    ++t_;
    draw();
    r.observation = observation();
    const bool end = t_ >= length_;
    r.terminated = end && terminate_;
    r.truncated = end && !terminate_;
    return r;
  }

  void saveState(BinaryWriter& out) const override
  {
    out.write<int32_t>(t_);
    out.writeMatrix(point_);
    out.writeRng(rng_);
  }
  void loadState(BinaryReader& in) override
  {
    t_ = in.read<int32_t>();
    in.readMatrix(point_);
    in.readRng(rng_);
  }

private:
  void draw()
  {
    point_[0] = uniform(rng_, -1.0, 1.0);
    point_[1] = uniform(rng_, -1.0, 1.0);
  }
  Eigen::VectorXd observation() const
  {
    Eigen::VectorXd o(3);
    o << point_[0], point_[1], static_cast<double>(t_) / length_;
    return o;
  }

  int length_;
  bool terminate_;
  Rng rng_;
  int t_ = 0;
  Eigen::Vector2d point_ = Eigen::Vector2d::Zero();
  env::Space obs_space_;
  env::Space act_space_;
};

/// A small, fast config for unit tests.
inline PpoConfig smallConfig()
{
  PpoConfig c;
  c.actor_hidden_sizes = {16, 16};
  c.critic_hidden_sizes = {16, 16};
  c.n_steps = 32;
  c.minibatch_size = 8;
  c.n_epochs = 2;
  c.gamma = 0.99;
  return c;
}

/// Drives `agent` on `env` for `steps` training steps from the env's current episode (`obs`, updated),
/// calling episodeStart(0) at each reset; returns the actions sent to the env.
inline std::vector<Eigen::VectorXd> drive(PpoAgent& agent, env::Env& env, Eigen::VectorXd& obs, int steps)
{
  std::vector<Eigen::VectorXd> actions;
  for (int t = 0; t < steps; ++t)
  {
    const Eigen::VectorXd a = agent.act(obs);
    env::StepResult r = env.step(a);
    agent.observe(rl::singleEnvStep(obs, a, r.reward, r.observation, r.terminated, r.truncated));
    actions.push_back(a);
    obs = r.observation;
    if (r.terminated || r.truncated)
    {
      obs = env.reset();
      agent.episodeStart(0);
    }
  }
  return actions;
}

inline std::string agentBytes(const Agent& agent)
{
  BinaryWriter w;
  agent.save(w, SaveOptions());
  return w.release();
}

inline bool bitIdentical(const Eigen::Ref<const Eigen::VectorXf>& a, const Eigen::Ref<const Eigen::VectorXf>& b)
{
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<size_t>(a.size())) == 0;
}

inline bool bitIdentical(const std::vector<Eigen::VectorXd>& a, const std::vector<Eigen::VectorXd>& b)
{
  if (a.size() != b.size())
    return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].size() != b[i].size() ||
        std::memcmp(a[i].data(), b[i].data(), sizeof(double) * static_cast<size_t>(a[i].size())) != 0)
      return false;
  return true;
}

}  // namespace snake_rl::rl::test
