// Ornstein-Uhlenbeck and Gaussian action noise.
#include "snake_rl/rl/noise.h"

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
constexpr char kTag[] = "snake_rl::rl::ActionNoise";
constexpr uint32_t kVersion = 1;

int checkedDim(int dim, const char* who)
{
  if (dim <= 0)
    throw InvalidArgument(std::string(who) + ": dim " + std::to_string(dim) + " must be positive");
  return dim;
}

void checkSigma(double sigma, const char* who)
{
  if (!(sigma >= 0.0) || !std::isfinite(sigma))
    throw InvalidArgument(std::string(who) + ": sigma " + std::to_string(sigma) + " must be finite and >= 0");
}
}  // namespace

ActionNoise::ActionNoise(int dim, uint64_t seed)
  : value_(Eigen::VectorXd::Zero(checkedDim(dim, "ActionNoise"))), rng_(seed)
{
}

void ActionNoise::save(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.write<uint32_t>(kVersion);
  out.writeString(name());
  out.write<int32_t>(dim());
  out.writeMatrix(value_);
  out.writeRng(rng_);
}

void ActionNoise::load(BinaryReader& in)
{
  in.expectTag(kTag);
  detail::readVersion(in, "ActionNoise", kVersion);
  const std::string kind = in.readString();
  if (kind != name())
    in.fail("noise kind '" + kind.substr(0, 64) + "' in the data, '" + name() + "' in this object");
  detail::readExpected<int32_t>(in, "ActionNoise dim", dim());
  auto value = detail::readMatrixAs<Eigen::VectorXd>(in, "ActionNoise value", dim(), 1);
  if (!value.allFinite())
    in.fail("ActionNoise value is not finite");
  Rng rng;
  in.readRng(rng);
  value_ = value;
  rng_ = rng;
}

OrnsteinUhlenbeckNoise::OrnsteinUhlenbeckNoise(int dim, uint64_t seed, const OrnsteinUhlenbeckConfig& config)
  : ActionNoise(dim, seed), config_(config)
{
  checkSigma(config.sigma, "OrnsteinUhlenbeckNoise");
  if (!(config.dt > 0.0) || !std::isfinite(config.dt))
    throw InvalidArgument("OrnsteinUhlenbeckNoise: dt " + std::to_string(config.dt) + " must be > 0");
  // |1 - theta dt| < 1 keeps the discrete AR(1) stable; theta dt = 0 is a random walk, allowed.
  const double theta_dt = config.theta * config.dt;
  if (!(theta_dt >= 0.0 && theta_dt < 2.0))
    throw InvalidArgument("OrnsteinUhlenbeckNoise: theta * dt = " + std::to_string(theta_dt) + " must lie in [0, 2)");
  if (!std::isfinite(config.mu) || !std::isfinite(config.x0))
    throw InvalidArgument("OrnsteinUhlenbeckNoise: mu and x0 must be finite");
  reset();
}

const Eigen::VectorXd& OrnsteinUhlenbeckNoise::sample()
{
  const double scale = config_.sigma * std::sqrt(config_.dt);
  for (Eigen::Index i = 0; i < value_.size(); ++i)
    value_(i) += config_.theta * (config_.mu - value_(i)) * config_.dt + scale * normal(rng_);
  return value_;
}

void OrnsteinUhlenbeckNoise::reset()
{
  value_.setConstant(config_.x0);
}

GaussianNoise::GaussianNoise(int dim, uint64_t seed, double sigma) : ActionNoise(dim, seed), sigma_(sigma)
{
  checkSigma(sigma, "GaussianNoise");
}

const Eigen::VectorXd& GaussianNoise::sample()
{
  for (Eigen::Index i = 0; i < value_.size(); ++i)
    value_(i) = sigma_ * normal(rng_);
  return value_;
}

}  // namespace rl
}  // namespace snake_rl
