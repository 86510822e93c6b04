// Adaptive parameter-space noise: stddev adaptation, weight perturbation, action-space distance.
#include "snake_rl/rl/adaptive_param_noise.h"

#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace rl
{
namespace
{
constexpr char kTag[] = "snake_rl::rl::AdaptiveParamNoise";
constexpr uint32_t kVersion = 1;
}  // namespace

AdaptiveParamNoise::AdaptiveParamNoise(uint64_t seed, const AdaptiveParamNoiseConfig& config)
  : config_(config), current_stddev_(config.initial_stddev), rng_(seed)
{
  if (!(config.initial_stddev > 0.0) || !std::isfinite(config.initial_stddev))
    throw InvalidArgument("AdaptiveParamNoise: initial_stddev " + std::to_string(config.initial_stddev) +
                          " must be > 0");
  if (!(config.desired_action_stddev > 0.0) || !std::isfinite(config.desired_action_stddev))
    throw InvalidArgument("AdaptiveParamNoise: desired_action_stddev " + std::to_string(config.desired_action_stddev) +
                          " must be > 0");
  if (!(config.adoption_coefficient > 1.0) || !std::isfinite(config.adoption_coefficient))
    throw InvalidArgument("AdaptiveParamNoise: adoption_coefficient " + std::to_string(config.adoption_coefficient) +
                          " must be > 1");
}

double AdaptiveParamNoise::adapt(double distance)
{
  if (!(distance >= 0.0) || !std::isfinite(distance))
    throw InvalidArgument("AdaptiveParamNoise::adapt: distance " + std::to_string(distance) +
                          " must be finite and >= 0");
  if (distance > config_.desired_action_stddev)
    current_stddev_ /= config_.adoption_coefficient;
  else
    current_stddev_ *= config_.adoption_coefficient;
  return current_stddev_;
}

void AdaptiveParamNoise::perturb(const float* params, float* out, size_t n)
{
  perturbParameters(params, out, n, current_stddev_, rng_);
}

void AdaptiveParamNoise::perturb(const Eigen::Ref<const Eigen::VectorXf>& params, Eigen::Ref<Eigen::VectorXf> out)
{
  if (params.size() != out.size())
    throw ShapeError("AdaptiveParamNoise::perturb: params has " + std::to_string(params.size()) + " elements, out " +
                     std::to_string(out.size()));
  perturbParameters(params.data(), out.data(), static_cast<size_t>(params.size()), current_stddev_, rng_);
}

void AdaptiveParamNoise::save(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  out.write<double>(current_stddev_);
  out.writeRng(rng_);
}

void AdaptiveParamNoise::load(BinaryReader& in)
{
  in.expectTag(kTag);
  detail::readVersion(in, "AdaptiveParamNoise", kVersion);
  const auto stddev = in.read<double>();
  if (!(stddev > 0.0) || !std::isfinite(stddev))
    in.fail("AdaptiveParamNoise stddev " + std::to_string(stddev) + " must be > 0");
  Rng rng;
  in.readRng(rng);
  current_stddev_ = stddev;
  rng_ = rng;
}

void perturbParameters(const float* params, float* out, size_t n, double stddev, Rng& rng)
{
  if (!(stddev >= 0.0) || !std::isfinite(stddev))
    throw InvalidArgument("perturbParameters: stddev " + std::to_string(stddev) + " must be finite and >= 0");
  for (size_t i = 0; i < n; ++i)
    out[i] = static_cast<float>(static_cast<double>(params[i]) + stddev * normal(rng));
}

double actionSpaceDistance(const Eigen::Ref<const Eigen::MatrixXf>& a, const Eigen::Ref<const Eigen::MatrixXf>& b)
{
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.size() == 0)
    throw ShapeError("actionSpaceDistance: shapes " + std::to_string(a.rows()) + "x" + std::to_string(a.cols()) +
                     " and " + std::to_string(b.rows()) + "x" + std::to_string(b.cols()) +
                     " must match and be non-empty");
  // Double accumulation: a float sum of squares over a large batch loses digits.
  return std::sqrt((a.cast<double>() - b.cast<double>()).squaredNorm() / static_cast<double>(a.size()));
}

}  // namespace rl
}  // namespace snake_rl
