// Adam: one fused pass over the flat vectors per step (float: on the SIMD path in use, simd.h); serialization
// of its state.
#include "snake_rl/nn/adam.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>

#if defined(__SSE__)
#include <immintrin.h>
#endif

#include "simd.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace nn
{
namespace
{
// Empty string when valid, else what is wrong.
std::string checkConfig(const AdamConfig& c)
{
  if (!(c.learning_rate >= 0.0) || !std::isfinite(c.learning_rate))
    return "learning_rate must be finite and >= 0, got " + std::to_string(c.learning_rate);
  if (!(c.beta1 >= 0.0 && c.beta1 < 1.0))
    return "beta1 must be in [0, 1), got " + std::to_string(c.beta1);
  if (!(c.beta2 >= 0.0 && c.beta2 < 1.0))
    return "beta2 must be in [0, 1), got " + std::to_string(c.beta2);
  if (!(c.epsilon > 0.0) || !std::isfinite(c.epsilon))
    return "epsilon must be finite and > 0, got " + std::to_string(c.epsilon);
  return {};
}

constexpr const char* kAdamTag = "snake_rl.nn.Adam";
}  // namespace

template <typename Scalar>
Adam<Scalar>::Adam(Index num_params, const AdamConfig& config) : config_(config)
{
  if (num_params < 0)
    throw InvalidArgument("Adam: negative parameter count " + std::to_string(num_params));
  const std::string problem = checkConfig(config);
  if (!problem.empty())
    throw InvalidArgument("Adam: " + problem);
  m_ = Vector<Scalar>::Zero(num_params);
  v_ = Vector<Scalar>::Zero(num_params);
}

template <typename Scalar>
void Adam<Scalar>::step(VectorRef<Scalar> params, const VectorCRef<Scalar>& grads)
{
  if (params.size() != m_.size() || grads.size() != m_.size())
    throw ShapeError("Adam::step: " + std::to_string(params.size()) + " parameters and " +
                     std::to_string(grads.size()) + " gradients, the optimizer was built for " +
                     std::to_string(m_.size()));
  ++t_;
  const double t = static_cast<double>(t_);
  const auto step_size = static_cast<Scalar>(config_.learning_rate / (1.0 - std::pow(config_.beta1, t)));
  const auto inv_sqrt_bc2 = static_cast<Scalar>(1.0 / std::sqrt(1.0 - std::pow(config_.beta2, t)));
  const auto b1 = static_cast<Scalar>(config_.beta1);
  const auto b2 = static_cast<Scalar>(config_.beta2);
  const auto c1 = static_cast<Scalar>(1.0 - config_.beta1);
  const auto c2 = static_cast<Scalar>(1.0 - config_.beta2);
  const auto eps = static_cast<Scalar>(config_.epsilon);
  Scalar* p = params.data();
  const Scalar* g = grads.data();
  Scalar* m = m_.data();
  Scalar* v = v_.data();
  const Index n = m_.size();
#if defined(__SSE__)
  // A weight whose gradient is exactly zero (a dead relu unit) has m decaying by beta1 per step into the
  // denormal range, where it sticks at the smallest denormal and slows every later step; flush instead.
  struct FlushDenormals
  {
    unsigned saved = _mm_getcsr();
    FlushDenormals() { _mm_setcsr(saved | 0x8040U); }  // FTZ | DAZ
    ~FlushDenormals() { _mm_setcsr(saved); }
  } flush_denormals;
#elif defined(__aarch64__)
  struct FlushDenormals  // the same through FPCR.FZ (bit 24)
  {
    uint64_t saved = 0;
    FlushDenormals()
    {
      asm volatile("mrs %0, fpcr" : "=r"(saved));
      asm volatile("msr fpcr, %0" : : "r"(saved | (uint64_t{1} << 24)));
    }
    ~FlushDenormals() { asm volatile("msr fpcr, %0" : : "r"(saved)); }
  } flush_denormals;
#endif
  if constexpr (std::is_same<Scalar, float>::value)
    if (const detail::simd::Kernels* k = detail::simd::active(); k != nullptr)
    {
      // The SIMD path's fused pass (simd.h): one read of p, g, m, v and one write of p, m, v.
      k->adam_step(p, g, m, v, n, detail::simd::AdamScalars{b1, b2, c1, c2, step_size, inv_sqrt_bc2, eps});
      return;
    }
  // Eigen's vectorized sqrt and division (a plain loop stays scalar: std::sqrt may set errno). Chunks keep
  // p, g, m, v in L1 across the three statements.
  constexpr Index kChunk = 1024;
  for (Index start = 0; start < n; start += kChunk)
  {
    const Index len = std::min(kChunk, n - start);
    Eigen::Map<Eigen::Array<Scalar, Eigen::Dynamic, 1>> pa(p + start, len);
    Eigen::Map<const Eigen::Array<Scalar, Eigen::Dynamic, 1>> ga(g + start, len);
    Eigen::Map<Eigen::Array<Scalar, Eigen::Dynamic, 1>> ma(m + start, len);
    Eigen::Map<Eigen::Array<Scalar, Eigen::Dynamic, 1>> va(v + start, len);
    ma = b1 * ma + c1 * ga;
    va = b2 * va + c2 * ga.square();
    pa -= step_size * ma / (va.sqrt() * inv_sqrt_bc2 + eps);
  }
}

template <typename Scalar>
void Adam<Scalar>::setLearningRate(double learning_rate)
{
  if (!(learning_rate >= 0.0) || !std::isfinite(learning_rate))
    throw InvalidArgument("Adam::setLearningRate: rate must be finite and >= 0, got " + std::to_string(learning_rate));
  config_.learning_rate = learning_rate;
}

template <typename Scalar>
void Adam<Scalar>::reset()
{
  m_.setZero();
  v_.setZero();
  t_ = 0;
}

template <typename Scalar>
void Adam<Scalar>::save(BinaryWriter& out) const
{
  out.writeTag(kAdamTag);
  out.write<double>(config_.learning_rate);
  out.write<double>(config_.beta1);
  out.write<double>(config_.beta2);
  out.write<double>(config_.epsilon);
  out.write<int64_t>(t_);
  out.writeMatrix(m_);
  out.writeMatrix(v_);
}

template <typename Scalar>
void Adam<Scalar>::load(BinaryReader& in)
{
  in.expectTag(kAdamTag);
  AdamConfig config;
  config.learning_rate = in.read<double>();
  config.beta1 = in.read<double>();
  config.beta2 = in.read<double>();
  config.epsilon = in.read<double>();
  const std::string problem = checkConfig(config);
  if (!problem.empty())
    in.fail("Adam: " + problem);
  const auto t = in.read<int64_t>();
  if (t < 0)
    in.fail("Adam: negative step count " + std::to_string(t));
  Vector<Scalar> m(m_.size());
  Vector<Scalar> v(v_.size());
  try
  {
    in.readMatrix(m);
    in.readMatrix(v);
  }
  catch (const SerializationError& e)
  {
    throw SerializationError(std::string(e.what()) + " (Adam moments for " + std::to_string(m_.size()) +
                             " parameters)");
  }
  config_ = config;
  t_ = t;
  m_ = std::move(m);
  v_ = std::move(v);
}

template class Adam<float>;
template class Adam<double>;

}  // namespace nn
}  // namespace snake_rl
