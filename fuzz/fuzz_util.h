// Shared by the libFuzzer targets in fuzz/ (scripts/run_fuzzers.sh builds and runs them): what counts as an
// expected failure, and the memory budget under which a fuzzed config may build an agent.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "snake_rl/common/error.h"
#include "snake_rl/rl/ddpg_agent.h"
#include "snake_rl/rl/dqn_agent.h"
#include "snake_rl/rl/ppo_agent.h"
#include "snake_rl/train/config.h"
#include "snake_rl/train/run_config.h"

namespace snake_rl::fuzz
{
inline std::string bytesOf(const uint8_t* data, size_t size)
{
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// A broken property of the code under test (not an input it refused): a finding. Aborts, so libFuzzer saves
/// the input as a crash.
[[noreturn]] inline void violated(const std::string& what)
{
  std::fprintf(stderr, "FUZZ PROPERTY VIOLATED: %s\n", what.c_str());
  std::abort();
}

namespace detail
{
/// Weights of a chain of dense layers in -> hidden... -> out.
inline uint64_t denseParameters(int in, const std::vector<int>& hidden, int out)
{
  uint64_t total = 0;
  uint64_t prev = static_cast<uint64_t>(in);
  for (int w : hidden)
  {
    total += (prev + 1) * static_cast<uint64_t>(w);
    prev = static_cast<uint64_t>(w);
  }
  return total + (prev + 1) * static_cast<uint64_t>(out);
}
}  // namespace detail

/// Whether the agent `config` asks for fits in the fuzzers' memory (-rss_limit_mb=2048) and time (-timeout=10) for
/// a few training steps. A config may legitimately ask for gigabytes or minutes per step (the per-key limits of
/// src/rl/checks.h allow 16 layers of 16384 units and a 50M-transition replay buffer): such configs are not
/// findings, so the targets do not build them. Throws ConfigError for an agent section that does not validate
/// (what makeAgent would throw). `obs_dim` and `act_dim` bound the env's.
inline bool agentFitsBudget(const train::RunConfig& config, int obs_dim, int act_dim)
{
  constexpr uint64_t kMaxParameters = uint64_t{1} << 20;   // per network
  constexpr uint64_t kMaxStoredSteps = uint64_t{1} << 17;  // replay transitions, rollout steps
  constexpr uint64_t kMaxBatch = uint64_t{1} << 12;
  constexpr uint64_t kMaxWork = uint64_t{1} << 28;  // parameters x samples of one update (~1 s here)
  const auto u = [](int x) { return x < 0 ? uint64_t{0} : static_cast<uint64_t>(x); };
  const auto params = [&](const std::vector<int>& actor, const std::vector<int>& critic)
  {
    const uint64_t a = detail::denseParameters(obs_dim, actor, act_dim);
    const uint64_t c = detail::denseParameters(obs_dim + act_dim, critic, 2);
    return a > kMaxParameters || c > kMaxParameters ? ~uint64_t{0} : a + c;
  };
  // Each factor is bounded before the product, so it cannot wrap.
  const auto fits = [&](uint64_t p, uint64_t stored, uint64_t batch, uint64_t repeats)
  {
    return p <= 2 * kMaxParameters && stored <= kMaxStoredSteps && batch <= kMaxBatch && repeats <= 1024 &&
           p * batch * repeats <= kMaxWork;
  };
  if (config.algorithm == "ppo")
  {
    rl::PpoConfig c;
    train::readFields(config.agent, c, "agent");
    c.validate();
    // An update makes n_epochs passes over the rollout.
    return fits(params(c.actor_hidden_sizes, c.critic_hidden_sizes), u(c.n_steps), u(c.n_steps), u(c.n_epochs));
  }
  if (config.algorithm == "dqn")
  {
    rl::DqnConfig c;
    train::readFields(config.agent, c, "agent");
    c.validate();
    return fits(params(c.hidden_sizes, {}), c.buffer_size, u(c.batch_size), u(c.gradient_steps));
  }
  if (config.algorithm == "ddpg")
  {
    rl::DdpgConfig c;
    train::readFields(config.agent, c, "agent");
    c.validate();
    return fits(params(c.actor_hidden, c.critic_hidden), c.buffer_size, u(c.batch_size), 3 * u(c.gradient_steps));
  }
  return true;  // random, wave, steer_wave: a few numbers
}

/// The envs of the fuzzed configs: the built-in ones (no URDF paths read from the fuzzed text: the targets must
/// not wander the file system).
inline bool isBuiltinEnv(const std::string& env)
{
  return env == "cartpole" || env == "pendulum" || env == "swimmer";
}

}  // namespace snake_rl::fuzz
