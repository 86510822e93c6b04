// Running mean and variance, SB3's update_from_moments transcribed term by term.
#include "snake_rl/common/running_mean_std.h"

#include <cmath>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace
{
const char* const kTag = "RunningMeanStd";
}

RunningMeanStd::RunningMeanStd(int dim, double epsilon)
  : mean_(Eigen::VectorXd::Zero(dim)), var_(Eigen::VectorXd::Ones(dim)), count_(epsilon)
{
  if (dim <= 0)
    throw InvalidArgument("RunningMeanStd: dim must be positive, got " + std::to_string(dim));
  if (!(epsilon >= 0.0) || !std::isfinite(epsilon))
    throw InvalidArgument("RunningMeanStd: epsilon must be finite and >= 0, got " + std::to_string(epsilon));
}

void RunningMeanStd::update(const Eigen::Ref<const Eigen::VectorXd>& x)
{
  if (x.size() != dim())
    throw ShapeError("RunningMeanStd::update: sample has " + std::to_string(x.size()) + " entries, expected " +
                     std::to_string(dim()));
  for (int i = 0; i < dim(); ++i)
    if (!std::isfinite(x[i]))
      throw InvalidArgument("RunningMeanStd: sample at index " + std::to_string(i) + " is not finite (" +
                            std::to_string(x[i]) + ")");
  // updateFromMoments with a batch of one (variance 0, count 1), term by term, without the temporaries. The
  // same numbers bit for bit where the compiler does not fuse multiply-adds (the portable x86-64 build); where
  // it does (aarch64, -march=native), the two orders of operations may differ in the last bit.
  const double tot_count = count_ + 1.0;
  for (int i = 0; i < dim(); ++i)
  {
    const double delta = x[i] - mean_[i];
    mean_[i] += delta / tot_count;
    var_[i] = (var_[i] * count_ + delta * delta * count_ / tot_count) / tot_count;
  }
  count_ = tot_count;
}

void RunningMeanStd::updateBatch(const Eigen::MatrixXd& batch)
{
  if (batch.rows() != dim())
    throw ShapeError("RunningMeanStd::updateBatch: batch has " + std::to_string(batch.rows()) + " rows, expected " +
                     std::to_string(dim()));
  if (batch.cols() == 0)
    return;
  const double n = static_cast<double>(batch.cols());
  const Eigen::VectorXd batch_mean = batch.rowwise().sum() / n;
  // Two-pass variance: no cancellation for streams with a large mean.
  const Eigen::VectorXd batch_var = (batch.colwise() - batch_mean).array().square().rowwise().sum() / n;
  updateFromMoments(batch_mean, batch_var, n);
}

void RunningMeanStd::updateFromMoments(const Eigen::VectorXd& batch_mean, const Eigen::VectorXd& batch_var,
                                       double batch_count)
{
  if (batch_mean.size() != dim() || batch_var.size() != dim())
    throw ShapeError("RunningMeanStd::updateFromMoments: moments have " + std::to_string(batch_mean.size()) + " and " +
                     std::to_string(batch_var.size()) + " entries, expected " + std::to_string(dim()));
  if (!(batch_count > 0.0) || !std::isfinite(batch_count))
    throw InvalidArgument("RunningMeanStd::updateFromMoments: batch_count must be positive and finite, got " +
                          std::to_string(batch_count));
  // Non-finite data would poison the statistics for the rest of the run; reject it where it enters.
  for (int i = 0; i < dim(); ++i)
    if (!std::isfinite(batch_mean[i]) || !std::isfinite(batch_var[i]) || batch_var[i] < 0.0)
      throw InvalidArgument("RunningMeanStd: sample moments at index " + std::to_string(i) + " are not finite (mean " +
                            std::to_string(batch_mean[i]) + ", var " + std::to_string(batch_var[i]) + ")");

  const Eigen::ArrayXd delta = (batch_mean - mean_).array();
  const double tot_count = count_ + batch_count;
  const Eigen::ArrayXd new_mean = mean_.array() + delta * batch_count / tot_count;
  const Eigen::ArrayXd m_a = var_.array() * count_;
  const Eigen::ArrayXd m_b = batch_var.array() * batch_count;
  const Eigen::ArrayXd m_2 = m_a + m_b + delta.square() * count_ * batch_count / tot_count;
  mean_ = new_mean.matrix();
  var_ = (m_2 / tot_count).matrix();
  count_ = tot_count;
}

Eigen::VectorXd RunningMeanStd::normalize(const Eigen::VectorXd& x, double epsilon, double clip) const
{
  if (x.size() != dim())
    throw ShapeError("RunningMeanStd::normalize: input has " + std::to_string(x.size()) + " entries, expected " +
                     std::to_string(dim()));
  const Eigen::ArrayXd z = (x - mean_).array() / (var_.array() + epsilon).sqrt();
  return z.max(-clip).min(clip).matrix();
}

void RunningMeanStd::assign(const Eigen::VectorXd& mean, const Eigen::VectorXd& var, double count)
{
  if (mean.size() != dim() || var.size() != dim())
    throw ShapeError("RunningMeanStd::assign: statistics have " + std::to_string(mean.size()) + " and " +
                     std::to_string(var.size()) + " entries, expected " + std::to_string(dim()));
  if (!(count > 0.0) || !std::isfinite(count) || !mean.allFinite() || !var.allFinite() || (var.array() < 0.0).any())
    throw InvalidArgument("RunningMeanStd::assign: invalid statistics (count " + std::to_string(count) + ")");
  mean_ = mean;
  var_ = var;
  count_ = count;
}

void RunningMeanStd::save(BinaryWriter& out) const
{
  out.writeTag(kTag);
  out.writeMatrix(mean_);
  out.writeMatrix(var_);
  out.write<double>(count_);
}

void RunningMeanStd::load(BinaryReader& in)
{
  in.expectTag(kTag);
  // Read into copies so a failed load leaves the statistics as they were.
  Eigen::VectorXd mean(dim());
  Eigen::VectorXd var(dim());
  in.readMatrix(mean);
  in.readMatrix(var);
  const auto count = in.read<double>();
  if (!(count >= 0.0) || !mean.allFinite() || !var.allFinite() || (var.array() < 0.0).any())
    in.fail("RunningMeanStd: corrupt statistics");
  mean_ = std::move(mean);
  var_ = std::move(var);
  count_ = count;
}

}  // namespace snake_rl
