// DQN's config checks: every key of the agent section, each refusal a ConfigError naming the key.
#include "snake_rl/rl/dqn_config.h"

#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/rl/dqn_model.h"

namespace snake_rl::rl
{
namespace
{
void requirePositive(const std::string& key, double x)
{
  if (!(x > 0.0) || !std::isfinite(x))
    detail::badKey(key, "must be positive, got " + std::to_string(x));
}

void requireUnit(const std::string& key, double x)
{
  if (!(x >= 0.0 && x <= 1.0))
    detail::badKey(key, "must lie in [0, 1], got " + std::to_string(x));
}
}  // namespace

void DqnConfig::validate() const
{
  if (const std::string why = detail::hiddenSizesProblem(hidden_sizes); !why.empty())
    throw ConfigError("agent.hidden_sizes" + why);
  dqnActivation(*this);
  dqnInit(*this);
  requirePositive("learning_rate", learning_rate);
  requirePositive("adam_epsilon", adam_epsilon);
  if (loss != "huber" && loss != "mse")
    detail::badKey("loss", "unknown '" + loss + "' (known: huber, mse)");
  requirePositive("huber_delta", huber_delta);
  if (!(max_grad_norm >= 0.0) || !std::isfinite(max_grad_norm))
    detail::badKey("max_grad_norm", "must be >= 0 (0: off), got " + std::to_string(max_grad_norm));
  requireUnit("gamma", gamma);
  if (const std::string why = detail::replaySizesProblem(buffer_size, batch_size); !why.empty())
    throw ConfigError("agent." + why);
  if (train_frequency <= 0)
    detail::badKey("train_frequency", "must be positive, got " + std::to_string(train_frequency));
  if (gradient_steps <= 0)
    detail::badKey("gradient_steps", "must be positive, got " + std::to_string(gradient_steps));
  if (target_update_interval == 0)
    detail::badKey("target_update_interval", "must be positive");
  if (!(tau > 0.0 && tau <= 1.0))
    detail::badKey("tau", "must lie in (0, 1], got " + std::to_string(tau));
  requireUnit("epsilon_start", epsilon_start);
  requireUnit("epsilon_end", epsilon_end);
  if (prioritized)
  {
    if (!(prioritized_alpha >= 0.0) || !std::isfinite(prioritized_alpha))
      detail::badKey("prioritized_alpha", "must be >= 0, got " + std::to_string(prioritized_alpha));
    requireUnit("prioritized_beta0", prioritized_beta0);
    if (prioritized_beta_steps == 0)
      detail::badKey("prioritized_beta_steps", "must be positive");
    requirePositive("prioritized_epsilon", prioritized_epsilon);
  }
}

}  // namespace snake_rl::rl
