// Action-space exploration noise for DDPG: Ornstein-Uhlenbeck (temporally correlated, as in Lillicrap et al.
// 2016 and baselines) and uncorrelated Gaussian, behind one small interface so the agent picks one by config.
// Parameter-space noise lives in adaptive_param_noise.h.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>

#include "snake_rl/common/random.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace rl
{
/// Vector-valued noise added to the actor's action; owns its seeded engine.
class ActionNoise
{
public:
  explicit ActionNoise(int dim, uint64_t seed);
  virtual ~ActionNoise() = default;

  /// Advances the process and returns the new value (dim); the reference stays valid until the next call.
  virtual const Eigen::VectorXd& sample() = 0;
  /// Called at the start of each episode.
  virtual void reset() = 0;
  virtual std::string name() const = 0;

  int dim() const { return static_cast<int>(value_.size()); }
  /// The value the last sample() returned (or the reset state).
  const Eigen::VectorXd& value() const { return value_; }
  void seed(uint64_t seed) { rng_.seed(seed); }

  /// Dim, current value and RNG state.
  void save(BinaryWriter& out) const;
  /// Throws SerializationError naming a kind or dim mismatch and leaves this object untouched.
  void load(BinaryReader& in);

protected:
  Eigen::VectorXd value_;  // (dim)
  Rng rng_;
};

/// Defaults are baselines' OrnsteinUhlenbeckActionNoise (and the DDPG paper's theta 0.15, sigma 0.2).
struct OrnsteinUhlenbeckConfig
{
  double theta = 0.15;  // mean-reversion rate
  double mu = 0.0;      // long-run mean
  double sigma = 0.2;   // diffusion scale
  double dt = 1e-2;     // integration step of the Euler-Maruyama discretization
  double x0 = 0.0;      // state after reset() (baselines: zeros when x0 is None)
};

/// x <- x + theta (mu - x) dt + sigma sqrt(dt) N(0, I), per dimension. The discrete process is an AR(1) with
/// coefficient a = 1 - theta dt: E[x_n] = mu + (x0 - mu) a^n, stationary variance sigma^2 dt / (1 - a^2)
/// (close to the continuous sigma^2 / (2 theta) for small dt).
class OrnsteinUhlenbeckNoise : public ActionNoise
{
public:
  /// Throws InvalidArgument for dim <= 0, sigma < 0, dt <= 0 or theta dt outside [0, 2) (unstable otherwise).
  OrnsteinUhlenbeckNoise(int dim, uint64_t seed, const OrnsteinUhlenbeckConfig& config = OrnsteinUhlenbeckConfig());

  const Eigen::VectorXd& sample() override;
  /// Back to x0 in every dimension.
  void reset() override;
  std::string name() const override { return "ornstein_uhlenbeck"; }
  const OrnsteinUhlenbeckConfig& config() const { return config_; }

private:
  OrnsteinUhlenbeckConfig config_;
};

/// Independent N(0, sigma^2) per dimension and call; reset() does nothing.
class GaussianNoise : public ActionNoise
{
public:
  /// Throws InvalidArgument for dim <= 0 or sigma < 0.
  GaussianNoise(int dim, uint64_t seed, double sigma = 0.1);

  const Eigen::VectorXd& sample() override;
  void reset() override {}
  std::string name() const override { return "gaussian"; }
  double sigma() const { return sigma_; }

private:
  double sigma_;
};

}  // namespace rl
}  // namespace snake_rl
