// Single-pass operations on flat parameter and gradient vectors.
#include "snake_rl/nn/parameters.h"

#include <cmath>
#include <string>

#include "snake_rl/common/error.h"

namespace snake_rl
{
namespace nn
{
namespace
{
template <typename Scalar>
Scalar clip(VectorRef<Scalar> grads, Scalar max_norm)
{
  if (!(max_norm > Scalar(0)))
    throw InvalidArgument("clipGradNorm: max_norm must be positive, got " + std::to_string(max_norm));
  // The squares are summed in double so a float vector of ~1e5 entries keeps its digits.
  const double norm = std::sqrt(grads.template cast<double>().squaredNorm());
  if (norm > static_cast<double>(max_norm))
    grads *= static_cast<Scalar>(static_cast<double>(max_norm) / norm);
  return static_cast<Scalar>(norm);
}

template <typename Scalar>
void soft(VectorRef<Scalar> target, const VectorCRef<Scalar>& online, Scalar tau)
{
  if (target.size() != online.size())
    throw ShapeError("softUpdate: target has " + std::to_string(target.size()) + " parameters, online has " +
                     std::to_string(online.size()));
  if (!(tau >= Scalar(0) && tau <= Scalar(1)))
    throw InvalidArgument("softUpdate: tau must be in [0, 1], got " + std::to_string(tau));
  target = tau * online + (Scalar(1) - tau) * target;
}

template <typename Scalar>
void noise(const VectorCRef<Scalar>& params, double stddev, Rng& rng, VectorRef<Scalar> out)
{
  if (params.size() != out.size())
    throw ShapeError("addGaussianNoise: input has " + std::to_string(params.size()) + " parameters, output has " +
                     std::to_string(out.size()));
  if (!(stddev >= 0.0) || !std::isfinite(stddev))
    throw InvalidArgument("addGaussianNoise: stddev must be finite and >= 0, got " + std::to_string(stddev));
  for (Index i = 0; i < params.size(); ++i)
    out(i) = params(i) + static_cast<Scalar>(stddev * normal(rng));
}
}  // namespace

float clipGradNorm(VectorRef<float> grads, float max_norm)
{
  return clip<float>(grads, max_norm);
}
double clipGradNorm(VectorRef<double> grads, double max_norm)
{
  return clip<double>(grads, max_norm);
}

void softUpdate(VectorRef<float> target, const VectorCRef<float>& online, float tau)
{
  soft<float>(target, online, tau);
}
void softUpdate(VectorRef<double> target, const VectorCRef<double>& online, double tau)
{
  soft<double>(target, online, tau);
}

void addGaussianNoise(const VectorCRef<float>& params, double stddev, Rng& rng, VectorRef<float> out)
{
  noise<float>(params, stddev, rng, out);
}
void addGaussianNoise(const VectorCRef<double>& params, double stddev, Rng& rng, VectorRef<double> out)
{
  noise<double>(params, stddev, rng, out);
}

}  // namespace nn
}  // namespace snake_rl
