// DDPG's config checks: every key of the agent section, each refusal a ConfigError naming the key.
#include "snake_rl/rl/ddpg_config.h"

#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"

namespace snake_rl::rl
{
namespace
{
void checkWidths(const std::vector<int>& widths, const char* key, bool allow_empty)
{
  if (!allow_empty && widths.empty())
    detail::badKey(key, "needs at least one hidden layer (the action enters the critic at its second layer)");
  const std::string why = detail::hiddenSizesProblem(widths);
  if (!why.empty())
    throw ConfigError(std::string("agent.") + key + why);
}

void checkPositive(double x, const char* key)
{
  if (!(x > 0.0) || !std::isfinite(x))
    detail::badKey(key, "must be finite and > 0, got " + detail::num(x));
}

void checkNonNegative(double x, const char* key)
{
  if (!(x >= 0.0) || !std::isfinite(x))
    detail::badKey(key, "must be finite and >= 0, got " + detail::num(x));
}
}  // namespace

void DdpgConfig::validate() const
{
  checkWidths(actor_hidden, "actor_hidden", true);
  checkWidths(critic_hidden, "critic_hidden", false);
  if (activation != "relu" && activation != "tanh")
    detail::badKey("activation", "must be relu or tanh, got '" + activation + "'");
  checkPositive(final_layer_init, "final_layer_init");
  checkPositive(actor_lr, "actor_lr");
  checkPositive(critic_lr, "critic_lr");
  if (!(gamma >= 0.0 && gamma <= 1.0))
    detail::badKey("gamma", "must be in [0, 1], got " + detail::num(gamma));
  if (!(tau > 0.0 && tau <= 1.0))
    detail::badKey("tau", "must be in (0, 1], got " + detail::num(tau));
  checkNonNegative(critic_weight_decay, "critic_weight_decay");
  checkNonNegative(max_grad_norm, "max_grad_norm");
  checkPositive(reward_scale, "reward_scale");
  if (const std::string why = detail::replaySizesProblem(buffer_size, batch_size); !why.empty())
    throw ConfigError("agent." + why);
  if (static_cast<uint64_t>(batch_size) > buffer_size)
    detail::badKey("batch_size", std::to_string(batch_size) + " exceeds buffer_size " + std::to_string(buffer_size));
  if (policy_delay <= 0)
    detail::badKey("policy_delay", "must be positive, got " + std::to_string(policy_delay));
  checkNonNegative(target_noise, "target_noise");
  checkNonNegative(target_noise_clip, "target_noise_clip");
  if (train_frequency <= 0)
    detail::badKey("train_frequency", "must be positive, got " + std::to_string(train_frequency));
  if (gradient_steps <= 0)
    detail::badKey("gradient_steps", "must be positive, got " + std::to_string(gradient_steps));
  checkPositive(observation_clip, "observation_clip");
  if (noise != "ou" && noise != "gaussian" && noise != "param" && noise != "none")
    detail::badKey("noise", "must be ou, gaussian, param or none, got '" + noise + "'");
  checkNonNegative(ou_theta, "ou_theta");
  checkNonNegative(ou_sigma, "ou_sigma");
  checkPositive(ou_dt, "ou_dt");
  if (!(ou_theta * ou_dt < 2.0))
    detail::badKey("ou_theta",
                   "ou_theta * ou_dt must be < 2 for a stable process, got " + detail::num(ou_theta * ou_dt));
  checkNonNegative(gaussian_sigma, "gaussian_sigma");
  checkPositive(param_noise_initial_stddev, "param_noise_initial_stddev");
  checkPositive(param_noise_target, "param_noise_target");
  if (!(param_noise_adoption > 1.0) || !std::isfinite(param_noise_adoption))
    detail::badKey("param_noise_adoption", "must be finite and > 1, got " + detail::num(param_noise_adoption));
  if (param_noise_adapt_every <= 0)
    detail::badKey("param_noise_adapt_every", "must be positive, got " + std::to_string(param_noise_adapt_every));
  if (param_noise_reperturb_every < 0)
    detail::badKey("param_noise_reperturb_every", "must be >= 0, got " + std::to_string(param_noise_reperturb_every));
}

}  // namespace snake_rl::rl
