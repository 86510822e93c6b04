// The normal/uniform mixture of PPO's morph mode: exact log-probabilities, their gradients and sampling.
#include "snake_rl/nn/normal_uniform_mixture.h"

#include <cmath>
#include <limits>
#include <string>

#include "snake_rl/common/error.h"
#include "workspace.h"

namespace snake_rl
{
namespace nn
{
namespace
{
template <typename Scalar>
void checkArguments(const char* who, const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std, Scalar weight,
                    const VectorCRef<Scalar>& low, const VectorCRef<Scalar>& high)
{
  // The messages are built only on failure: PPO calls this at every step, which must not allocate.
  const auto name = [who] { return std::string("NormalUniformMixture::") + who; };
  if (log_std.rows() != mean.rows() || (log_std.cols() != 1 && log_std.cols() != mean.cols()) ||
      low.size() != mean.rows() || high.size() != mean.rows())
    throw ShapeError(name() + ": mean is " + detail::shapeText(mean.rows(), mean.cols()) + ", log-std " +
                     detail::shapeText(log_std.rows(), log_std.cols()) + ", bounds " + std::to_string(low.size()) +
                     " and " + std::to_string(high.size()) + " (expected log-std " + std::to_string(mean.rows()) +
                     "x1 or the mean's shape, bounds " + std::to_string(mean.rows()) + ")");
  if (!(weight >= Scalar(0) && weight < Scalar(1)))
    throw InvalidArgument(name() + ": the uniform weight must lie in [0, 1), got " + std::to_string(weight));
  for (Index i = 0; i < low.size(); ++i)
    if (!(std::isfinite(low[i]) && std::isfinite(high[i]) && low[i] < high[i]))
      throw InvalidArgument(name() + ": dimension " + std::to_string(i) + "'s box [" + std::to_string(low[i]) + ", " +
                            std::to_string(high[i]) + "] is not finite with low < high");
}

template <typename Scalar>
void checkActions(const char* who, const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& actions)
{
  if (actions.rows() != mean.rows() || actions.cols() != mean.cols())
    throw ShapeError(std::string("NormalUniformMixture::") + who + ": mean is " +
                     detail::shapeText(mean.rows(), mean.cols()) + ", actions " +
                     detail::shapeText(actions.rows(), actions.cols()));
}

// The two components' log-densities of one entry, each with its weight: log((1 - w) N) and log(w U), the
// latter -inf outside the box or for w = 0.
template <typename Scalar>
struct Parts
{
  Scalar log_normal;   // log((1 - w) N(a; mean, std^2))
  Scalar log_uniform;  // log(w [low <= a <= high] / (high - low))
  Scalar log_p;        // log of their sum
  Scalar z;            // (a - mean) / std
};

template <typename Scalar>
Parts<Scalar> parts(Scalar a, Scalar mean, Scalar log_std, Scalar log_keep, Scalar log_weight, Scalar low, Scalar high)
{
  Parts<Scalar> p{};
  p.z = (a - mean) * std::exp(-log_std);
  p.log_normal = log_keep + Scalar(-0.5) * p.z * p.z - log_std - detail::kHalfLog2Pi<Scalar>;
  p.log_uniform =
      (a >= low && a <= high) ? log_weight - std::log(high - low) : -std::numeric_limits<Scalar>::infinity();
  // log-sum-exp; the normal part is finite (w < 1), so the larger term is too.
  const Scalar m = std::max(p.log_normal, p.log_uniform);
  p.log_p = m + std::log(std::exp(p.log_normal - m) + std::exp(p.log_uniform - m));
  return p;
}

template <typename Scalar>
Scalar logOrMinusInf(Scalar x)
{
  return x > Scalar(0) ? std::log(x) : -std::numeric_limits<Scalar>::infinity();
}
}  // namespace

template <typename Scalar>
void NormalUniformMixture<Scalar>::logProb(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                                           Scalar weight, const VectorCRef<Scalar>& low, const VectorCRef<Scalar>& high,
                                           const MatrixCRef<Scalar>& actions, RowVector<Scalar>& log_prob)
{
  checkArguments<Scalar>("logProb", mean, log_std, weight, low, high);
  checkActions<Scalar>("logProb", mean, actions);
  const Scalar log_keep = std::log1p(-weight);
  const Scalar log_weight = logOrMinusInf(weight);
  log_prob.resize(mean.cols());
  for (Index j = 0; j < mean.cols(); ++j)
  {
    const Index c = log_std.cols() == 1 ? 0 : j;
    Scalar sum = 0;
    for (Index i = 0; i < mean.rows(); ++i)
      sum += parts(actions(i, j), mean(i, j), log_std(i, c), log_keep, log_weight, low[i], high[i]).log_p;
    log_prob(j) = sum;
  }
}

template <typename Scalar>
void NormalUniformMixture<Scalar>::logProbBackward(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                                                   Scalar weight, const VectorCRef<Scalar>& low,
                                                   const VectorCRef<Scalar>& high, const MatrixCRef<Scalar>& actions,
                                                   const Eigen::Ref<const RowVector<Scalar>>& grad_log_prob,
                                                   const Grads& grads)
{
  checkArguments<Scalar>("logProbBackward", mean, log_std, weight, low, high);
  checkActions<Scalar>("logProbBackward", mean, actions);
  if (grad_log_prob.size() != mean.cols())
    throw ShapeError("NormalUniformMixture::logProbBackward: dL/dlog_prob has " + std::to_string(grad_log_prob.size()) +
                     " entries, the batch has " + std::to_string(mean.cols()));
  const Scalar log_keep = std::log1p(-weight);
  const Scalar log_weight = logOrMinusInf(weight);
  if (grads.mean != nullptr)
    grads.mean->resize(mean.rows(), mean.cols());
  if (grads.log_std != nullptr)
    grads.log_std->setZero(log_std.rows(), log_std.cols());
  Scalar dw = 0;
  for (Index j = 0; j < mean.cols(); ++j)
  {
    const Index c = log_std.cols() == 1 ? 0 : j;
    const Scalar g = grad_log_prob(j);
    for (Index i = 0; i < mean.rows(); ++i)
    {
      const Parts<Scalar> p = parts(actions(i, j), mean(i, j), log_std(i, c), log_keep, log_weight, low[i], high[i]);
      const Scalar r = std::exp(p.log_normal - p.log_p);  // the normal part's share of p
      if (grads.mean != nullptr)
        (*grads.mean)(i, j) = g * r * p.z * std::exp(-log_std(i, c));
      if (grads.log_std != nullptr)
        (*grads.log_std)(i, c) += g * r * (p.z * p.z - Scalar(1));
      if (grads.weight != nullptr)
      {
        // d/dw of log((1 - w) N + w U) = (U - N) / p, with N and U the unweighted densities.
        const Scalar n_over_p = std::exp(p.log_normal - log_keep - p.log_p);
        const Scalar u_over_p = (actions(i, j) >= low[i] && actions(i, j) <= high[i])
                                    ? std::exp(-std::log(high[i] - low[i]) - p.log_p)
                                    : Scalar(0);
        dw += g * (u_over_p - n_over_p);
      }
    }
  }
  if (grads.weight != nullptr)
    *grads.weight = dw;
}

template <typename Scalar>
void NormalUniformMixture<Scalar>::sample(const MatrixCRef<Scalar>& mean, const MatrixCRef<Scalar>& log_std,
                                          Scalar weight, const VectorCRef<Scalar>& low, const VectorCRef<Scalar>& high,
                                          Rng& rng, Matrix<Scalar>& actions)
{
  checkArguments<Scalar>("sample", mean, log_std, weight, low, high);
  actions.resize(mean.rows(), mean.cols());
  for (Index j = 0; j < mean.cols(); ++j)
  {
    const Index c = log_std.cols() == 1 ? 0 : j;
    for (Index i = 0; i < mean.rows(); ++i)
    {
      const bool from_uniform = uniform01(rng) < static_cast<double>(weight);
      if (from_uniform)
        actions(i, j) = static_cast<Scalar>(uniform(rng, static_cast<double>(low[i]), static_cast<double>(high[i])));
      else
        actions(i, j) = mean(i, j) + std::exp(log_std(i, c)) * static_cast<Scalar>(normal(rng));
    }
  }
}

template <typename Scalar>
Scalar NormalUniformMixture<Scalar>::stddev(Scalar log_std, Scalar weight, Scalar low, Scalar high)
{
  const Scalar width = high - low;
  return std::sqrt((Scalar(1) - weight) * std::exp(Scalar(2) * log_std) + weight * width * width / Scalar(12));
}

template struct NormalUniformMixture<float>;
template struct NormalUniformMixture<double>;

}  // namespace nn
}  // namespace snake_rl
