// NormalizeObservation (SB3's VecNormalize for observations, gym's NormalizeObservation): observations
// scaled by running statistics, so one learning rate suits envs whose state variables differ by orders of
// magnitude (the swimmer's angles and velocities).
#pragma once

#include "snake_rl/common/running_mean_std.h"
#include "snake_rl/env/wrapper.h"

namespace snake_rl::env
{
/// Returns clip((obs - mean) / sqrt(var + epsilon), -clip, clip). While training, every raw observation
/// (from reset() and step()) first updates the statistics, as SB3 does; setTraining(false) freezes them for
/// evaluation. The statistics are a RunningMeanStd, by default with SB3's pseudo-count 1e-4 (a mean 0,
/// var 1 prior). That prior adds about 1e-4 (1 + mean^2) / n to the variance after n samples: invisible for
/// ordinary observations, but it inflates the scale of a dimension whose mean is large and whose spread is
/// tiny (mean 100, std 0.01: +50% std after 20000 samples). count_epsilon = 0 gives exact sample moments.
/// A non-finite observation (a diverged simulation) is passed on but never enters the statistics.
class NormalizeObservation : public Wrapper
{
public:
  static constexpr double kCountEpsilon = 1e-4;

  /// SB3's defaults: clip 10, epsilon 1e-8, count_epsilon 1e-4. Throws InvalidArgument unless the inner
  /// observation space is a Box, clip > 0 (infinity allowed), epsilon >= 0 and count_epsilon >= 0.
  explicit NormalizeObservation(EnvPtr inner, double clip = 10.0, double epsilon = 1e-8, bool training = true,
                                double count_epsilon = kCountEpsilon);

  /// Box(-clip, clip) in every dimension.
  const Space& observationSpace() const override { return observation_space_; }
  Eigen::VectorXd reset(std::optional<uint64_t> seed = std::nullopt) override;
  StepResult step(const Eigen::VectorXd& action) override;
  /// Writes the statistics, then the inner state. The training flag is a mode its owner sets (like a
  /// network's train/eval switch), not state, so loading leaves it as it is.
  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

  void setTraining(bool training) { training_ = training; }
  bool training() const { return training_; }
  /// Mutable so an evaluation env can take over the training env's statistics.
  RunningMeanStd& statistics() { return rms_; }
  const RunningMeanStd& statistics() const { return rms_; }
  /// Normalizes a raw observation with the current statistics (no update).
  Eigen::VectorXd normalize(const Eigen::VectorXd& raw) const { return rms_.normalize(raw, epsilon_, clip_); }

  double clip() const { return clip_; }
  double epsilon() const { return epsilon_; }

private:
  Eigen::VectorXd process(const Eigen::VectorXd& raw);

  double clip_;
  double epsilon_;
  bool training_;
  Space observation_space_;
  RunningMeanStd rms_;
};

}  // namespace snake_rl::env
