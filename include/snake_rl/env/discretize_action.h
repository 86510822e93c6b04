// DiscretizeAction: presents a continuous (Box) action space as Discrete, so DQN can drive Pendulum and the
// swimmer, as the thesis did.
#pragma once

#include <vector>

#include "snake_rl/env/wrapper.h"

namespace snake_rl::env
{
/// `bins` evenly spaced values per action dimension: bin k maps to low + k (high - low) / (bins - 1), so
/// bin 0 is `low` and bin bins-1 is exactly `high`. The action space is Discrete(bins^dim).
/// For dim > 1 the index is a number in base `bins` whose digits are the per-dimension bins, the LAST
/// dimension varying fastest (C order, numpy's unravel_index(index, (bins,) * dim)):
///   index = k_0 bins^(dim-1) + ... + k_(dim-2) bins + k_(dim-1).
class DiscretizeAction : public Wrapper
{
public:
  /// Throws InvalidArgument unless the inner action space is a Box with finite bounds, bins >= 2 and
  /// bins^dim fits an int.
  DiscretizeAction(EnvPtr inner, int bins);

  const Space& actionSpace() const override { return action_space_; }
  /// Throws InvalidArgument for a non-index action (wrong size, NaN, Inf, fraction, out of range).
  StepResult step(const Eigen::VectorXd& action) override;
  /// Writes a tag and the bin count (so a mismatched wrapper chain fails to load), then the inner state.
  void saveState(BinaryWriter& out) const override;
  void loadState(BinaryReader& in) override;

  int bins() const { return bins_; }
  /// The continuous action (dim x 1) that discrete `index` stands for. Throws InvalidArgument if out of range.
  Eigen::VectorXd toContinuous(int index) const;

private:
  int bins_;
  Space action_space_;
  Eigen::VectorXd low_;   // (dim x 1) of the inner action space
  Eigen::VectorXd high_;  // (dim x 1)
};

}  // namespace snake_rl::env
