// Weight initialization: orthogonal (Saxe et al.; the PPO implementations' default) and fan-in uniform
// (the DDPG paper's and PyTorch's Linear default). Draws come only from the caller's snake_rl::Rng, in a
// fixed order, so the same seed gives the same weights; the draws are made in double, so float and double
// networks built from the same seed agree to rounding.
#pragma once

#include "snake_rl/common/random.h"
#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
enum class WeightInit
{
  Orthogonal,    // W W^T = gain^2 I (wide or square W) or W^T W = gain^2 I (tall W)
  FanInUniform,  // W_ij ~ U(-gain / sqrt(fan_in), gain / sqrt(fan_in))
};

enum class BiasInit
{
  Zero,
  FanInUniform,  // b_i ~ U(-1 / sqrt(fan_in), 1 / sqrt(fan_in)), no gain (PyTorch's Linear)
};

struct InitConfig
{
  WeightInit weights = WeightInit::FanInUniform;
  BiasInit bias = BiasInit::FanInUniform;
  double hidden_gain = 1.0;  // every layer but the last; sqrt(2) with orthogonal init for relu/tanh trunks (PPO)
  double output_gain = 1.0;  // the last layer (or dueling head); PPO uses 0.01 for the policy mean, 1 for values
  double log_std = 0.0;      // initial value of every log-std parameter of a Gaussian head
};

/// Fills `w` (rows x cols) with a random orthogonal matrix times `gain`: the Q factor of the Householder QR of
/// a Gaussian matrix, with signs fixed by R's diagonal so the distribution is uniform (Haar).
template <typename Scalar>
void orthogonalInit(Eigen::Ref<Matrix<Scalar>> w, double gain, Rng& rng);

/// Fills `w` with U(-gain / sqrt(fan_in), gain / sqrt(fan_in)), fan_in = w.cols(), in column-major order.
template <typename Scalar>
void fanInUniformInit(Eigen::Ref<Matrix<Scalar>> w, double gain, Rng& rng);

/// Initializes one bound layer: weights, then bias.
template <typename Scalar>
void initDense(Dense<Scalar>& layer, WeightInit weights, BiasInit bias, double gain, Rng& rng);

}  // namespace nn
}  // namespace snake_rl
