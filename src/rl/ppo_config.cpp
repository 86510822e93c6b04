// PPO's config checks: every key of the agent section, each refusal a ConfigError naming the key.
#include "snake_rl/rl/ppo_config.h"

#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/rl/ppo_model.h"

namespace snake_rl::rl
{
namespace
{
void requirePositive(const std::string& key, double x)
{
  if (!(x > 0.0) || !std::isfinite(x))
    detail::badKey(key, "must be positive, got " + detail::num(x));
}

void requireNonNegative(const std::string& key, double x, const char* zero_means)
{
  if (!(x >= 0.0) || !std::isfinite(x))
    detail::badKey(key, std::string("must be >= 0 (0: ") + zero_means + "), got " + detail::num(x));
}

void requireUnit(const std::string& key, double x)
{
  if (!(x >= 0.0 && x <= 1.0))
    detail::badKey(key, "must lie in [0, 1], got " + detail::num(x));
}

void requireWeight(const std::string& key, double w)
{
  if (!(w >= 0.0 && w < 1.0))
    detail::badKey(key, "must lie in [0, 1), got " + detail::num(w));
}

void checkHidden(const std::string& key, const std::vector<int>& sizes)
{
  const std::string why = detail::hiddenSizesProblem(sizes);
  if (!why.empty())
    throw ConfigError("agent." + key + why);
}
}  // namespace

PpoStdMode ppoStdMode(const std::string& name)
{
  if (name == "learned")
    return PpoStdMode::Learned;
  if (name == "fixed")
    return PpoStdMode::Fixed;
  if (name == "uniform")
    return PpoStdMode::Uniform;
  if (name == "normal")
    return PpoStdMode::Normal;
  if (name == "adaptive")
    return PpoStdMode::Adaptive;
  if (name == "morph")
    return PpoStdMode::Morph;
  detail::badKey("std_mode", "unknown '" + name + "' (known: learned, fixed, uniform, normal, adaptive, morph)");
}

void PpoConfig::validate() const
{
  checkHidden("actor_hidden_sizes", actor_hidden_sizes);
  checkHidden("critic_hidden_sizes", critic_hidden_sizes);
  ppoActivation(*this);
  ppoInit(*this, 1.0, 0.0);
  if (!std::isfinite(log_std_init))
    detail::badKey("log_std_init", "must be finite, got " + detail::num(log_std_init));
  if (n_steps <= 0 || n_steps > detail::kMaxRolloutSteps)
    detail::badKey("n_steps",
                   "must lie in [1, " + std::to_string(detail::kMaxRolloutSteps) + "], got " + std::to_string(n_steps));
  if (rollout_episodes < 0)
    detail::badKey("rollout_episodes",
                   "must be >= 0 (0: update every n_steps), got " + std::to_string(rollout_episodes));
  requirePositive("lr_actor", lr_actor);
  requirePositive("lr_critic", lr_critic);
  if (anneal_lr && anneal_steps == 0)
    detail::badKey("anneal_steps", "must be positive when anneal_lr is on");
  requirePositive("adam_epsilon", adam_epsilon);
  if (n_epochs <= 0)
    detail::badKey("n_epochs", "must be positive, got " + std::to_string(n_epochs));
  if (minibatch_size <= 0 || minibatch_size > detail::kMaxBatchSize)
    detail::badKey("minibatch_size", "must lie in [1, " + std::to_string(detail::kMaxBatchSize) + "], got " +
                                         std::to_string(minibatch_size));
  requireUnit("gamma", gamma);
  requireUnit("gae_lambda", gae_lambda);
  requirePositive("clip_range", clip_range);
  requireNonNegative("clip_range_vf", clip_range_vf, "off");
  if (!std::isfinite(ent_coef))
    detail::badKey("ent_coef", "must be finite, got " + detail::num(ent_coef));
  requireNonNegative("max_grad_norm", max_grad_norm, "off");
  requireNonNegative("target_kl", target_kl, "off");
  requirePositive("obs_clip", obs_clip);
  requirePositive("reward_clip", reward_clip);
  const PpoStdMode mode = ppoStdMode(std_mode);
  if (mode == PpoStdMode::Fixed)
    requirePositive("fixed_std", fixed_std);
  if (mode == PpoStdMode::Adaptive)
  {
    requirePositive("adaptive_move_target", adaptive_move_target);
    if (!(std::isfinite(adaptive_std_rate) && adaptive_std_rate > 1.0 && adaptive_std_rate <= 2.0))
      detail::badKey("adaptive_std_rate", "must lie in (1, 2], got " + detail::num(adaptive_std_rate));
    requirePositive("adaptive_std_min", adaptive_std_min);
    if (!(std::isfinite(adaptive_std_max) && adaptive_std_max >= adaptive_std_min))
      detail::badKey("adaptive_std_max", "must be finite and >= adaptive_std_min (" + detail::num(adaptive_std_min) +
                                             "), got " + detail::num(adaptive_std_max));
    if (!(fixed_std >= adaptive_std_min && fixed_std <= adaptive_std_max))
      detail::badKey("fixed_std",
                     "is the adaptive mode's initial std and must lie in [adaptive_std_min, adaptive_std_max] = [" +
                         detail::num(adaptive_std_min) + ", " + detail::num(adaptive_std_max) + "], got " +
                         detail::num(fixed_std));
  }
  if (mode == PpoStdMode::Morph)
  {
    requirePositive("morph_std", morph_std);
    requireWeight("morph_weight_init", morph_weight_init);
    if (morph_drive == "schedule")
    {
      requireWeight("morph_weight_final", morph_weight_final);
      if (anneal_steps == 0)
        detail::badKey("anneal_steps", "must be positive for the morph schedule");
    }
    else if (morph_drive == "adaptive")
    {
      requirePositive("morph_move_target", morph_move_target);
      if (!(std::isfinite(morph_rate) && morph_rate > 1.0 && morph_rate <= 2.0))
        detail::badKey("morph_rate", "must lie in (1, 2], got " + detail::num(morph_rate));
      if (!(morph_weight_min > 0.0 && morph_weight_min < 1.0))
        detail::badKey("morph_weight_min", "must lie in (0, 1), got " + detail::num(morph_weight_min));
      if (!(morph_weight_max >= morph_weight_min && morph_weight_max < 1.0))
        detail::badKey("morph_weight_max", "must lie in [morph_weight_min (" + detail::num(morph_weight_min) +
                                               "), 1), got " + detail::num(morph_weight_max));
      if (!(morph_weight_init >= morph_weight_min && morph_weight_init <= morph_weight_max))
        detail::badKey("morph_weight_init", "must lie in [morph_weight_min, morph_weight_max] = [" +
                                                detail::num(morph_weight_min) + ", " + detail::num(morph_weight_max) +
                                                "], got " + detail::num(morph_weight_init));
    }
    else
    {
      detail::badKey("morph_drive", "unknown '" + morph_drive + "' (known: adaptive, schedule)");
    }
  }
  if (mode == PpoStdMode::Uniform)
  {
    requirePositive("uniform_std_low", uniform_std_low);
    requirePositive("uniform_std_high", uniform_std_high);
    if (uniform_std_high < uniform_std_low)
      detail::badKey("uniform_std_high", "must be >= uniform_std_low (" + detail::num(uniform_std_low) + "), got " +
                                             detail::num(uniform_std_high));
  }
  if (mode == PpoStdMode::Normal)
  {
    if (!std::isfinite(normal_std_mean))
      detail::badKey("normal_std_mean", "must be finite, got " + detail::num(normal_std_mean));
    requireNonNegative("normal_std_stddev", normal_std_stddev, "always the mean");
    requirePositive("normal_std_min", normal_std_min);
  }
}

}  // namespace snake_rl::rl
