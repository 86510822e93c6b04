// Adam (Kingma & Ba 2015) over a flat parameter vector, one fused pass per step, with bias correction:
//   t += 1,  m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2
//   p -= lr * m_hat / (sqrt(v_hat) + eps),  m_hat = m / (1 - b1^t),  v_hat = v / (1 - b2^t)
// (evaluated as PyTorch does: p -= (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)).
// The state (hyperparameters, step count, m, v) serializes bit-exactly for checkpoints.
#pragma once

#include <cstdint>

#include "snake_rl/nn/types.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace nn
{
struct AdamConfig
{
  double learning_rate = 1e-3;  // step size alpha; setLearningRate() changes it between steps (annealing)
  double beta1 = 0.9;           // decay rate of the first-moment average, in [0, 1)
  double beta2 = 0.999;         // decay rate of the second-moment average, in [0, 1)
  double epsilon = 1e-8;        // added to sqrt(v_hat) for stability, > 0
};

template <typename Scalar>
class Adam
{
public:
  /// Throws InvalidArgument for a negative size or hyperparameters outside their ranges.
  explicit Adam(Index num_params, const AdamConfig& config = AdamConfig());

  /// One update of `params` from `grads` (both num_params long; ShapeError otherwise).
  void step(VectorRef<Scalar> params, const VectorCRef<Scalar>& grads);
  /// The same for anything with params() and grads() (Mlp).
  template <typename Network>
  void step(Network& network)
  {
    step(network.params(), network.grads());
  }

  /// Throws InvalidArgument for a negative or non-finite rate.
  void setLearningRate(double learning_rate);
  double learningRate() const { return config_.learning_rate; }
  const AdamConfig& config() const { return config_; }
  Index numParams() const { return m_.size(); }
  int64_t stepCount() const { return t_; }
  const Vector<Scalar>& firstMoment() const { return m_; }
  const Vector<Scalar>& secondMoment() const { return v_; }
  /// Zero moments and step count (the hyperparameters stay).
  void reset();

  void save(BinaryWriter& out) const;
  /// Throws SerializationError on a wrong section, a different parameter count or bad hyperparameters,
  /// and leaves this optimizer untouched.
  void load(BinaryReader& in);

private:
  AdamConfig config_;
  Vector<Scalar> m_;
  Vector<Scalar> v_;
  int64_t t_ = 0;
};

}  // namespace nn
}  // namespace snake_rl
