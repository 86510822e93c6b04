// Adaptive parameter-space noise (Plappert et al. 2018, "Parameter Space Noise for Exploration"; baselines'
// AdaptiveParamNoiseSpec): the DDPG agent perturbs a copy of the actor's weights with N(0, stddev^2) and, every
// few steps, measures how far the perturbed actor's actions move from the unperturbed ones; stddev is scaled
// so that this distance tracks a target.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>

#include "snake_rl/common/random.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace rl
{
/// baselines' class defaults are 0.1 / 0.1 / 1.01; its DDPG command line (`adaptive-param_0.2`) sets both
/// stddevs to 0.2. The target distance here is 0.2, the initial stddev 0.1.
struct AdaptiveParamNoiseConfig
{
  double initial_stddev = 0.1;         // parameter stddev before any adaptation
  double desired_action_stddev = 0.2;  // target action-space distance delta
  double adoption_coefficient = 1.01;  // multiplicative step of each adaptation (> 1)
};

class AdaptiveParamNoise
{
public:
  /// Throws InvalidArgument for a non-positive stddev or target, or a coefficient <= 1.
  explicit AdaptiveParamNoise(uint64_t seed, const AdaptiveParamNoiseConfig& config = AdaptiveParamNoiseConfig());

  /// distance > desired: stddev /= coefficient, else stddev *= coefficient (baselines' rule). Returns the new
  /// stddev. Throws InvalidArgument for a negative or non-finite distance.
  double adapt(double distance);
  /// The parameter stddev the next perturbation uses.
  double current() const { return current_stddev_; }
  const AdaptiveParamNoiseConfig& config() const { return config_; }

  /// out[i] = params[i] + N(0, current()^2) from this object's engine; see perturbParameters.
  void perturb(const float* params, float* out, size_t n);
  void perturb(const Eigen::Ref<const Eigen::VectorXf>& params, Eigen::Ref<Eigen::VectorXf> out);

  /// Back to initial_stddev (a new run, not a new episode: the adaptation carries over episodes).
  void reset() { current_stddev_ = config_.initial_stddev; }
  void seed(uint64_t seed) { rng_.seed(seed); }

  /// Current stddev and RNG state.
  void save(BinaryWriter& out) const;
  /// Throws SerializationError on a wrong section or a non-positive stddev and leaves this object untouched.
  void load(BinaryReader& in);

private:
  AdaptiveParamNoiseConfig config_;
  double current_stddev_;
  Rng rng_;
};

/// out[i] = params[i] + stddev * N(0, 1) for i < n, drawn in index order; `out` may equal `params`. The agent
/// passes the actor's flat parameter vector: our MLPs have no layer norm, so every weight and bias is perturbed
/// (baselines perturbs all actor variables except layer-norm scales and offsets). Throws InvalidArgument for a
/// negative or non-finite stddev.
void perturbParameters(const float* params, float* out, size_t n, double stddev, Rng& rng);

/// sqrt(mean((a - b)^2)) over all elements: the action-space distance between the actions of the actor and of
/// its perturbed copy on the same observations, as baselines measures it. Throws ShapeError unless a and b have
/// the same, non-empty shape.
double actionSpaceDistance(const Eigen::Ref<const Eigen::MatrixXf>& a,   // (act_dim x B)
                           const Eigen::Ref<const Eigen::MatrixXf>& b);  // (act_dim x B)

}  // namespace rl
}  // namespace snake_rl
