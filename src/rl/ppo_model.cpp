// PPO's networks (built from the config) and its clipped surrogate.
#include "snake_rl/rl/ppo_model.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/random.h"
#include "snake_rl/nn/gaussian_head.h"

namespace snake_rl::rl
{
// ---- networks ----

nn::Activation ppoActivation(const PpoConfig& c)
{
  return detail::activationKey(c.activation, "tanh, relu, identity");
}

nn::InitConfig ppoInit(const PpoConfig& c, double output_gain, double log_std)
{
  nn::InitConfig init;
  if (c.init == "orthogonal")
  {
    init.weights = nn::WeightInit::Orthogonal;
    init.bias = nn::BiasInit::Zero;
    init.hidden_gain = std::sqrt(2.0);
    init.output_gain = output_gain;
  }
  else if (c.init == "fan_in_uniform")
  {
    init.weights = nn::WeightInit::FanInUniform;
    init.bias = nn::BiasInit::FanInUniform;
  }
  else
  {
    detail::badKey("init", "unknown '" + c.init + "' (known: orthogonal, fan_in_uniform)");
  }
  init.log_std = log_std;
  return init;
}

nn::MlpConfig ppoNetwork(const PpoConfig& c, const std::vector<int>& hidden, int in, int out, nn::Head head)
{
  nn::MlpConfig m;
  m.sizes.push_back(in);
  for (int h : hidden)
    m.sizes.push_back(h);
  m.sizes.push_back(out);
  m.hidden = ppoActivation(c);
  m.output = nn::Activation::Identity;
  m.head = head;
  return m;
}

nn::Mlp<float> makePpoNetwork(const nn::MlpConfig& config, const nn::InitConfig& init, uint64_t seed)
{
  Rng rng(seed);
  return nn::Mlp<float>(config, init, rng);
}

// ---- the surrogate ----

SurrogateStats clippedSurrogate(const Eigen::Ref<const Eigen::RowVectorXf>& new_log_probs,
                                const Eigen::Ref<const Eigen::VectorXf>& old_log_probs,
                                const Eigen::Ref<const Eigen::VectorXf>& advantages, float clip_range,
                                Eigen::RowVectorXf& grad_new_log_probs)
{
  const Eigen::Index m = new_log_probs.size();
  if (old_log_probs.size() != m || advantages.size() != m)
    throw ShapeError("clippedSurrogate: " + std::to_string(m) + " new log-probs, " +
                     std::to_string(old_log_probs.size()) + " old log-probs, " + std::to_string(advantages.size()) +
                     " advantages");
  grad_new_log_probs.resize(m);
  SurrogateStats stats;
  if (m == 0)
    return stats;
  const double eps = clip_range;
  const double inv_m = 1.0 / static_cast<double>(m);
  double loss = 0.0;
  double kl = 0.0;
  double clipped = 0.0;
  for (Eigen::Index j = 0; j < m; ++j)
  {
    const double log_ratio = static_cast<double>(new_log_probs(j)) - static_cast<double>(old_log_probs(j));
    const double r = std::exp(log_ratio);
    const double a = advantages(j);
    loss -= std::min(r * a, std::clamp(r, 1.0 - eps, 1.0 + eps) * a);
    // Where the clipped term is the smaller one it is constant in the parameters: no gradient.
    const bool active = (a > 0.0 && r > 1.0 + eps) || (a < 0.0 && r < 1.0 - eps);
    grad_new_log_probs(j) = active ? 0.0f : static_cast<float>(-a * r * inv_m);
    kl += (r - 1.0) - log_ratio;
    if (std::abs(r - 1.0) > eps)
      clipped += 1.0;
  }
  stats.loss = loss * inv_m;
  stats.approx_kl = kl * inv_m;
  stats.clip_fraction = clipped * inv_m;
  return stats;
}

SurrogateStats clippedSurrogateGaussian(const Eigen::MatrixXf& mean, const Eigen::MatrixXf& log_std,
                                        const Eigen::MatrixXf& actions, const Eigen::VectorXf& old_log_probs,
                                        const Eigen::VectorXf& advantages, float clip_range, Eigen::MatrixXf& grad_mean,
                                        Eigen::MatrixXf& grad_log_std)
{
  if (log_std.rows() != mean.rows() || log_std.cols() != mean.cols())
    throw ShapeError("clippedSurrogateGaussian: log_std must have the shape of mean");
  Eigen::RowVectorXf log_probs;
  nn::GaussianHead<float>::logProb(mean, log_std, actions, log_probs);
  Eigen::RowVectorXf grad_log_probs;
  const SurrogateStats stats = clippedSurrogate(log_probs, old_log_probs, advantages, clip_range, grad_log_probs);
  nn::GaussianHead<float>::logProbGradMean(mean, log_std, actions, grad_log_probs, grad_mean);
  // d log N / d log_std_i = z_i^2 - 1
  const Eigen::ArrayXXf z = (actions - mean).array() * (-log_std.array()).exp();
  grad_log_std = ((z.square() - 1.0f).rowwise() * grad_log_probs.array()).matrix();
  return stats;
}

}  // namespace snake_rl::rl
