// Operations on a network's flat parameter or gradient vector, each a single pass: global-norm gradient
// clipping, soft (Polyak) target updates and Gaussian parameter-space noise. Overloaded for float and double
// rather than templated, so net.params() / net.grads() (Eigen maps) bind without naming the scalar.
#pragma once

#include "snake_rl/common/random.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
namespace nn
{
/// If ||grads||_2 > max_norm, scales grads to norm max_norm. Returns the norm before clipping.
/// Throws InvalidArgument for max_norm <= 0.
float clipGradNorm(VectorRef<float> grads, float max_norm);
double clipGradNorm(VectorRef<double> grads, double max_norm);

/// target = tau * online + (1 - tau) * target. Throws ShapeError for different sizes, InvalidArgument for
/// tau outside [0, 1].
void softUpdate(VectorRef<float> target, const VectorCRef<float>& online, float tau);
void softUpdate(VectorRef<double> target, const VectorCRef<double>& online, double tau);

/// out = params + stddev * N(0, 1), one snake_rl::normal draw per element in index order; `out` may be
/// `params`. Throws ShapeError for different sizes, InvalidArgument for a negative or non-finite stddev.
void addGaussianNoise(const VectorCRef<float>& params, double stddev, Rng& rng, VectorRef<float> out);
void addGaussianNoise(const VectorCRef<double>& params, double stddev, Rng& rng, VectorRef<double> out);

}  // namespace nn
}  // namespace snake_rl
