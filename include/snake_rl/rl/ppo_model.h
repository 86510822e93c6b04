// PPO's networks and losses: the actor and critic a PpoConfig describes (sizes, activation, initialization), and the
// clipped surrogate with its gradients.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/ppo_config.h"

namespace snake_rl::rl
{
/// agent.activation as the nn layer's; ConfigError naming the key for an unknown one.
nn::Activation ppoActivation(const PpoConfig& c);

/// agent.init with the given output-layer gain (orthogonal only) and initial log std; ConfigError for an unknown
/// scheme.
nn::InitConfig ppoInit(const PpoConfig& c, double output_gain, double log_std);

/// An MLP in -> hidden... -> out with agent.activation on the hidden layers, an identity output and `head`.
nn::MlpConfig ppoNetwork(const PpoConfig& c, const std::vector<int>& hidden, int in, int out, nn::Head head);

/// A network of `config` initialized by `init` from a generator seeded with `seed`.
nn::Mlp<float> makePpoNetwork(const nn::MlpConfig& config, const nn::InitConfig& init, uint64_t seed);

/// Statistics of the clipped surrogate on a batch.
struct SurrogateStats
{
  double loss = 0.0;           // -mean(min(r A, clip(r, 1 - eps, 1 + eps) A))
  double approx_kl = 0.0;      // mean((r - 1) - log r), SB3's estimator of KL(old || new)
  double clip_fraction = 0.0;  // fraction of samples with |r - 1| > eps
};

/// The clipped surrogate of PPO with r = exp(new_log_probs - old_log_probs), and dL/dnew_log_probs (1 x M):
/// -A r / M where the min takes the unclipped term, 0 where the clip is active (A > 0 and r > 1 + eps, or
/// A < 0 and r < 1 - eps). Throws ShapeError on mismatched sizes.
SurrogateStats clippedSurrogate(const Eigen::Ref<const Eigen::RowVectorXf>& new_log_probs,
                                const Eigen::Ref<const Eigen::VectorXf>& old_log_probs,
                                const Eigen::Ref<const Eigen::VectorXf>& advantages, float clip_range,
                                Eigen::RowVectorXf& grad_new_log_probs);

/// The same loss for a diagonal Gaussian with per-sample mean and log std (act_dim x M each), with its
/// gradients w.r.t. both (act_dim x M): the helper the tests use to see which samples the clip silences.
SurrogateStats clippedSurrogateGaussian(const Eigen::MatrixXf& mean, const Eigen::MatrixXf& log_std,
                                        const Eigen::MatrixXf& actions, const Eigen::VectorXf& old_log_probs,
                                        const Eigen::VectorXf& advantages, float clip_range, Eigen::MatrixXf& grad_mean,
                                        Eigen::MatrixXf& grad_log_std);

}  // namespace snake_rl::rl
