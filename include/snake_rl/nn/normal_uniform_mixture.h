// The action distribution of PPO's `morph` std mode: per action dimension a mixture of a normal around the
// policy mean and the uniform over the action box,
//
//   p_i(a) = (1 - w) N(a; mean_i, std_i^2) + w [low_i <= a <= high_i] / (high_i - low_i),
//
// and independent dimensions, so log p(a) = sum_i log p_i(a_i). One shape parameter, the uniform weight w in
// [0, 1), morphs it from the normal (w = 0) towards the uniform over the box (w -> 1). Its mode is the mean
// (for a mean inside the box; outside it, the clipped mean is the mode of what the env executes).
//
// Functions of the parameters, no storage: the mean comes from the network, the std and w from PPO's agent.
// log_std is (d x 1), shared by all columns, or (d x batch), one per sample, as in GaussianHead.
#pragma once

#include "snake_rl/common/random.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
template <typename Scalar>
struct NormalUniformMixture
{
  /// The gradients logProbBackward can return; null pointers skip one.
  struct Grads
  {
    Matrix<Scalar>* mean = nullptr;     // dL/dmean (d x batch)
    Matrix<Scalar>* log_std = nullptr;  // dL/dlog_std (the shape of log_std: summed over the batch when d x 1)
    Scalar* weight = nullptr;           // dL/dw
  };

  /// log p(actions) per column into log_prob (1 x batch). Throws ShapeError on mismatched shapes and
  /// InvalidArgument for w outside [0, 1) or a box that is not finite with low < high.
  static void logProb(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std, Scalar weight,
                      const VectorCRef<Scalar>& low, const VectorCRef<Scalar>& high, const MatrixCRef<Scalar>& actions,
                      RowVector<Scalar>& log_prob);

  /// Backpropagates dL/dlog_prob (1 x batch). With r_i = (1 - w) N_i / p_i the normal part's share of p_i:
  ///   d log p / d mean_i = r_i (a_i - mean_i) / std_i^2,   d log p / d log std_i = r_i (z_i^2 - 1),
  ///   d log p / d w = sum_i (U_i - N_i) / p_i.
  /// The requested gradients are overwritten, not accumulated.
  static void logProbBackward(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std, Scalar weight,
                              const VectorCRef<Scalar>& low, const VectorCRef<Scalar>& high,
                              const MatrixCRef<Scalar>& actions,
                              const Eigen::Ref<const RowVector<Scalar>>& grad_log_prob, const Grads& grads);

  /// One draw per entry, column by column: with probability w uniform over [low_i, high_i], else
  /// mean + std eps (eps from snake_rl::normal). Each entry draws its component, then its value, from `rng`.
  static void sample(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std, Scalar weight,
                     const VectorCRef<Scalar>& low, const VectorCRef<Scalar>& high, Rng& rng, Matrix<Scalar>& actions);

  /// The std of dimension i's mixture for a mean at the box's centre: sqrt((1 - w) std_i^2 + w width_i^2 / 12).
  static Scalar stddev(Scalar log_std, Scalar weight, Scalar low, Scalar high);
};

}  // namespace nn
}  // namespace snake_rl
