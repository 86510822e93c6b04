// Running mean and variance of a vector stream (Stable-Baselines3's RunningMeanStd): the observation
// normalizer of the env wrappers and of the agents. Serializable, so a resumed run normalizes exactly as
// the interrupted one would have.
#pragma once

#include <Eigen/Core>

#include <limits>

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

/// Per-dimension mean and (population) variance, merged batch by batch with the parallel-variance formula
/// (Chan et al.), exactly as SB3 does. Like SB3 the statistics start at mean 0, var 1 and a pseudo-count
/// `epsilon` (default 1e-4): the prior keeps the first normalized values finite and weighs next to nothing
/// after a few samples. `epsilon = 0` gives the plain count (the first batch then replaces the prior).
class RunningMeanStd
{
public:
  explicit RunningMeanStd(int dim, double epsilon = 1e-4);

  /// One sample (dim x 1): updateFromMoments with a batch of one, to rounding. Throws ShapeError for the wrong
  /// size, InvalidArgument for NaN or Inf (and then changes nothing). Allocates nothing: the agents' per-step
  /// path.
  void update(const Eigen::Ref<const Eigen::VectorXd>& x);
  /// A batch, one sample per column (dim x batch); equal to updating with each column in turn (up to
  /// rounding). An empty batch changes nothing.
  void updateBatch(const Eigen::MatrixXd& batch);
  /// Merges statistics computed elsewhere: `batch_var` is the population variance of `batch_count` samples.
  void updateFromMoments(const Eigen::VectorXd& batch_mean, const Eigen::VectorXd& batch_var, double batch_count);

  /// clip((x - mean) / sqrt(var + epsilon), -clip, clip), elementwise.
  Eigen::VectorXd normalize(const Eigen::VectorXd& x, double epsilon = 1e-8,
                            double clip = std::numeric_limits<double>::infinity()) const;

  int dim() const { return static_cast<int>(mean_.size()); }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& var() const { return var_; }
  double count() const { return count_; }

  /// Replaces the statistics (a checkpoint's). Throws ShapeError for the wrong sizes and InvalidArgument for a
  /// count <= 0 or a negative or non-finite mean or variance, and then changes nothing.
  void assign(const Eigen::VectorXd& mean, const Eigen::VectorXd& var, double count);

  void save(BinaryWriter& out) const;
  /// Throws SerializationError if the stored dimension differs from this one's.
  void load(BinaryReader& in);

private:
  Eigen::VectorXd mean_;  // (dim x 1)
  Eigen::VectorXd var_;   // (dim x 1)
  double count_;
};

}  // namespace snake_rl
