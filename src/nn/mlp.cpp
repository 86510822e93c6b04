// Mlp: layout of the flat vectors, the batched forward/backward over the dense kernels, target-network
// helpers and serialization.
#include "snake_rl/nn/mlp.h"

#include <cstring>
#include <iomanip>
#include <sstream>
#include <utility>

#include "kernels.h"
#include "snake_rl/common/error.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/nn/dueling_head.h"
#include "snake_rl/nn/parameters.h"
#include "workspace.h"

namespace snake_rl
{
namespace nn
{
namespace
{
constexpr const char* kMlpTag = "snake_rl.nn.Mlp";

std::string scalarName(size_t size)
{
  return size == sizeof(float) ? "float" : size == sizeof(double) ? "double" : "?";
}
}  // namespace

std::string headName(Head head)
{
  switch (head)
  {
    case Head::Plain:
      return "plain";
    case Head::Dueling:
      return "dueling";
    case Head::Gaussian:
      return "gaussian";
  }
  return "unknown";
}

void MlpConfig::validate() const
{
  if (sizes.size() < 2)
    throw ShapeError("MlpConfig: sizes needs at least 2 entries {input, ..., output}, got " +
                     std::to_string(sizes.size()));
  for (size_t i = 0; i < sizes.size(); ++i)
    if (sizes[i] <= 0)
      throw ShapeError("MlpConfig: sizes[" + std::to_string(i) + "] = " + std::to_string(sizes[i]) +
                       " must be positive (" +
                       (i == 0 ? std::string("input of layer 0") : "output of layer " + std::to_string(i - 1)) + ")");
  if (side_input_dim < 0)
    throw ShapeError("MlpConfig: side_input_dim = " + std::to_string(side_input_dim) + " must be >= 0");
  if (side_input_dim > 0 && (side_input_layer < 1 || side_input_layer >= numLayers()))
    throw ShapeError("MlpConfig: side_input_layer = " + std::to_string(side_input_layer) + " must be in [1, " +
                     std::to_string(numLayers() - 1) + "] for a network of " + std::to_string(numLayers()) +
                     " layers (a side input at layer 0 is just a longer input)");
  if (head == Head::Dueling && output != Activation::Identity)
    throw InvalidArgument("MlpConfig: a dueling head needs output = identity, got " + activationName(output));
}

std::string MlpConfig::describe() const
{
  std::ostringstream s;
  for (size_t i = 0; i < sizes.size(); ++i)
    s << (i ? "-" : "") << sizes[i];
  s << " " << activationName(hidden) << "/" << activationName(output);
  if (head != Head::Plain)
    s << " " << headName(head);
  if (side_input_dim > 0)
    s << " side " << side_input_dim << "@" << side_input_layer;
  return s.str();
}

bool MlpConfig::operator==(const MlpConfig& other) const
{
  const bool side_equal =
      side_input_dim == other.side_input_dim && (side_input_dim == 0 || side_input_layer == other.side_input_layer);
  return sizes == other.sizes && hidden == other.hidden && output == other.output && head == other.head && side_equal;
}

namespace
{
MlpConfig validated(MlpConfig config)
{
  config.validate();
  return config;
}

void writeConfig(BinaryWriter& out, const MlpConfig& c)
{
  out.write<uint64_t>(c.sizes.size());
  for (const Index s : c.sizes)
    out.write<int64_t>(s);
  out.write<uint8_t>(static_cast<uint8_t>(c.hidden));
  out.write<uint8_t>(static_cast<uint8_t>(c.output));
  out.write<uint8_t>(static_cast<uint8_t>(c.head));
  out.write<int64_t>(c.side_input_dim);
  out.write<int64_t>(c.side_input_layer);
}

// Reads the tag, scalar size and architecture save() wrote; anything malformed is a SerializationError.
template <typename Scalar>
MlpConfig readHeader(BinaryReader& in)
{
  in.expectTag(kMlpTag);
  const auto scalar_size = in.read<uint8_t>();
  if (scalar_size != sizeof(Scalar))
    in.fail("network holds " + scalarName(scalar_size) + " parameters, this network uses " +
            scalarName(sizeof(Scalar)));
  MlpConfig c;
  const auto n = in.read<uint64_t>();
  if (n > 1024)
    in.fail("corrupt network architecture (" + std::to_string(n) + " sizes)");
  c.sizes.resize(n);
  for (auto& s : c.sizes)
    s = in.read<int64_t>();
  const auto hidden = in.read<uint8_t>();
  const auto output = in.read<uint8_t>();
  const auto head = in.read<uint8_t>();
  if (hidden > 2 || output > 2 || head > 2)
    in.fail("corrupt network architecture (activation or head code out of range)");
  c.hidden = static_cast<Activation>(hidden);
  c.output = static_cast<Activation>(output);
  c.head = static_cast<Head>(head);
  c.side_input_dim = in.read<int64_t>();
  c.side_input_layer = in.read<int64_t>();
  try
  {
    c.validate();
  }
  catch (const Error& e)
  {
    in.fail(std::string("corrupt network architecture: ") + e.what());
  }
  // Check the size before allocating: a corrupt size list must not ask for gigabytes. In double, so absurd
  // sizes cannot overflow.
  double count = 0.0;
  for (Index k = 0; k < c.numLayers(); ++k)
  {
    const double side = c.side_input_dim > 0 && k == c.side_input_layer ? static_cast<double>(c.side_input_dim) : 0.0;
    const double out = static_cast<double>(c.sizes[k + 1]) + (c.head == Head::Dueling && k + 1 == c.numLayers());
    count += out * (static_cast<double>(c.sizes[k]) + side + 1.0);
  }
  if (c.head == Head::Gaussian)
    count += static_cast<double>(c.sizes.back());
  if (count * sizeof(Scalar) > static_cast<double>(in.remaining()))
  {
    // Printed as the double it is: a corrupt count may exceed 2^64, and converting that to an integer is undefined.
    std::ostringstream needs;
    needs << std::setprecision(15) << count;
    in.fail("a " + c.describe() + " network needs " + needs.str() + " parameters, more than the " +
            std::to_string(in.remaining()) + " bytes left");
  }
  return c;
}
}  // namespace

// ---- construction ----

template <typename Scalar>
Mlp<Scalar>::Mlp(MlpConfig config) : config_(validated(std::move(config))), gaussian_(config_.sizes.back())
{
  build();
}

template <typename Scalar>
Mlp<Scalar>::Mlp(MlpConfig config, const InitConfig& init, Rng& rng) : Mlp(std::move(config))
{
  initialize(init, rng);
}

template <typename Scalar>
void Mlp<Scalar>::build()
{
  const Index num_layers = config_.numLayers();
  layers_.clear();
  offsets_.clear();
  Index total = 0;
  for (Index k = 0; k < num_layers; ++k)
  {
    const bool last = k == num_layers - 1;
    const Index side = config_.side_input_dim > 0 && k == config_.side_input_layer ? config_.side_input_dim : 0;
    const Index in = config_.sizes[k] + side;
    const Index out = last && config_.head == Head::Dueling ? 1 + config_.sizes[k + 1] : config_.sizes[k + 1];
    const Activation act = !last                           ? config_.hidden
                           : config_.head == Head::Dueling ? Activation::Identity
                                                           : config_.output;
    layers_.emplace_back(in, out, act);
    offsets_.push_back(total);
    total += layers_.back().numParams();
  }
  if (config_.head == Head::Gaussian)
    total += gaussian_.numParams();
  params_ = Vector<Scalar>::Zero(total);
  grads_ = Vector<Scalar>::Zero(total);
  inputs_.assign(layers_.size(), Matrix<Scalar>());
  input_grads_.assign(layers_.size(), Matrix<Scalar>());
  bindAll();
}

template <typename Scalar>
void Mlp<Scalar>::bindAll()
{
  if (params_.size() == 0)  // a moved-from network: nothing to bind (and the moves must not throw)
    return;
  for (size_t k = 0; k < layers_.size(); ++k)
    layers_[k].bind(params_.data() + offsets_[k], grads_.data() + offsets_[k]);
  if (config_.head == Head::Gaussian)
  {
    const Index at = params_.size() - gaussian_.numParams();
    gaussian_.bind(params_.data() + at, grads_.data() + at);
  }
}

template <typename Scalar>
Mlp<Scalar>::Mlp(const Mlp& other)
  : config_(other.config_),
    layers_(other.layers_),
    offsets_(other.offsets_),
    gaussian_(other.gaussian_),
    params_(other.params_),
    grads_(other.grads_),
    inputs_(other.layers_.size()),
    input_grads_(other.layers_.size())
{
  bindAll();
}

template <typename Scalar>
Mlp<Scalar>& Mlp<Scalar>::operator=(const Mlp& other)
{
  if (this != &other)
  {
    Mlp copy(other);
    *this = std::move(copy);
  }
  return *this;
}

template <typename Scalar>
Mlp<Scalar>::Mlp(Mlp&& other) noexcept
  : config_(std::move(other.config_)),
    layers_(std::move(other.layers_)),
    offsets_(std::move(other.offsets_)),
    gaussian_(other.gaussian_),
    params_(std::move(other.params_)),
    grads_(std::move(other.grads_)),
    inputs_(std::move(other.inputs_)),
    output_(std::move(other.output_)),
    streams_(std::move(other.streams_)),
    top_delta_(std::move(other.top_delta_)),
    input_grads_(std::move(other.input_grads_)),
    side_grad_(std::move(other.side_grad_)),
    batch_(other.batch_),
    last_backward_(other.last_backward_),
    has_backward_(other.has_backward_)
{
  bindAll();
}

template <typename Scalar>
Mlp<Scalar>& Mlp<Scalar>::operator=(Mlp&& other) noexcept
{
  if (this != &other)
  {
    config_ = std::move(other.config_);
    layers_ = std::move(other.layers_);
    offsets_ = std::move(other.offsets_);
    gaussian_ = other.gaussian_;
    params_ = std::move(other.params_);
    grads_ = std::move(other.grads_);
    inputs_ = std::move(other.inputs_);
    output_ = std::move(other.output_);
    streams_ = std::move(other.streams_);
    top_delta_ = std::move(other.top_delta_);
    input_grads_ = std::move(other.input_grads_);
    side_grad_ = std::move(other.side_grad_);
    batch_ = other.batch_;
    last_backward_ = other.last_backward_;
    has_backward_ = other.has_backward_;
    bindAll();
  }
  return *this;
}

template <typename Scalar>
void Mlp<Scalar>::initialize(const InitConfig& init, Rng& rng)
{
  for (size_t k = 0; k < layers_.size(); ++k)
  {
    const double gain = k + 1 == layers_.size() ? init.output_gain : init.hidden_gain;
    initDense(layers_[k], init.weights, init.bias, gain, rng);
  }
  if (config_.head == Head::Gaussian)
    gaussian_.logStd().setConstant(static_cast<Scalar>(init.log_std));
}

// ---- forward / backward ----

template <typename Scalar>
ConstMatrixMap<Scalar> Mlp<Scalar>::forward(const MatrixCRef<Scalar>& input)
{
  return forwardImpl(input, nullptr);
}

template <typename Scalar>
ConstMatrixMap<Scalar> Mlp<Scalar>::forward(const MatrixCRef<Scalar>& input, const MatrixCRef<Scalar>& side_input)
{
  return forwardImpl(input, &side_input);
}

template <typename Scalar>
ConstMatrixMap<Scalar> Mlp<Scalar>::forwardImpl(const MatrixCRef<Scalar>& input, const MatrixCRef<Scalar>* side_input)
{
  if (input.rows() != inputDim())
    throw ShapeError("Mlp::forward: input is " + detail::shapeText(input.rows(), input.cols()) + ", layer 0 expects " +
                     std::to_string(inputDim()) + " rows (network " + config_.describe() + ")");
  const Index batch = input.cols();
  const Index side_layer = config_.side_input_layer;
  if (config_.side_input_dim > 0)
  {
    if (side_input == nullptr)
      throw ShapeError("Mlp::forward: network " + config_.describe() + " needs a side input of " +
                       std::to_string(config_.side_input_dim) + " rows at layer " + std::to_string(side_layer));
    if (side_input->rows() != config_.side_input_dim || side_input->cols() != batch)
      throw ShapeError("Mlp::forward: side input is " + detail::shapeText(side_input->rows(), side_input->cols()) +
                       ", layer " + std::to_string(side_layer) + " expects " +
                       detail::shapeText(config_.side_input_dim, batch) + " (network " + config_.describe() + ")");
  }
  else if (side_input != nullptr)
  {
    throw ShapeError("Mlp::forward: network " + config_.describe() + " has no side input");
  }

  const Index num_layers = numLayers();
  for (Index k = 0; k < num_layers; ++k)
    detail::reserveColumns(inputs_[k], layers_[k].inDim(), batch);
  detail::reserveColumns(output_, outputDim(), batch);
  if (config_.head == Head::Dueling)
    detail::reserveColumns(streams_, layers_.back().outDim(), batch);

  using StridedMap = Eigen::Map<Matrix<Scalar>, Eigen::Unaligned, Eigen::OuterStride<>>;
  // The input is copied so backward() never depends on the caller's buffer.
  StridedMap(inputs_[0].data(), inputDim(), batch, Eigen::OuterStride<>(inputs_[0].rows())) = input;
  if (side_input != nullptr)
  {
    Matrix<Scalar>& x = inputs_[side_layer];
    StridedMap(x.data() + config_.sizes[side_layer], config_.side_input_dim, batch, Eigen::OuterStride<>(x.rows())) =
        *side_input;
  }

  for (Index k = 0; k < num_layers; ++k)
  {
    const Dense<Scalar>& layer = layers_[k];
    detail::View<Scalar> y;
    if (k + 1 < num_layers)  // straight into the top rows of the next layer's input
      y = {inputs_[k + 1].data(), layer.outDim(), batch, inputs_[k + 1].rows()};
    else
      y = detail::live(config_.head == Head::Dueling ? streams_ : output_, batch);
    detail::denseForward<Scalar>({layer.weight().data(), layer.outDim(), layer.inDim(), layer.outDim()},
                                 layer.bias().data(), detail::live(inputs_[k], batch), y, layer.activation());
  }
  if (config_.head == Head::Dueling)
    DuelingHead<Scalar>::combine(detail::liveMap(streams_, batch),
                                 MatrixMap<Scalar>(output_.data(), outputDim(), batch));
  batch_ = batch;
  has_backward_ = false;
  return detail::liveMap(output_, batch);
}

template <typename Scalar>
ConstMatrixMap<Scalar> Mlp<Scalar>::backward(const MatrixCRef<Scalar>& grad_output, Grads what)
{
  if (batch_ < 0)
    throw InvalidArgument("Mlp::backward: called before forward() (network " + config_.describe() + ")");
  const Index num_layers = numLayers();
  if (grad_output.rows() != outputDim() || grad_output.cols() != batch_)
    throw ShapeError("Mlp::backward: gradient is " + detail::shapeText(grad_output.rows(), grad_output.cols()) +
                     ", layer " + std::to_string(num_layers - 1) + " output was " +
                     detail::shapeText(outputDim(), batch_) + " (network " + config_.describe() + ")");
  const Index batch = batch_;
  const Dense<Scalar>& top = layers_.back();
  detail::reserveColumns(top_delta_, top.outDim(), batch);
  for (Index k = 1; k < num_layers; ++k)
    detail::reserveColumns(input_grads_[k], layers_[k].inDim(), batch);
  if (what != Grads::Params)
    detail::reserveColumns(input_grads_[0], layers_[0].inDim(), batch);

  detail::View<Scalar> delta = detail::live(top_delta_, batch);
  if (config_.head == Head::Dueling)
    DuelingHead<Scalar>::combineBackward(grad_output, MatrixMap<Scalar>(top_delta_.data(), top.outDim(), batch));
  else
    detail::outputDelta<Scalar>(top.activation(), detail::live(output_, batch), detail::viewOf<Scalar>(grad_output),
                                delta);

  for (Index k = num_layers - 1; k >= 0; --k)
  {
    Dense<Scalar>& layer = layers_[k];
    const detail::ConstView<Scalar> x = detail::live(inputs_[k], batch);
    if (what != Grads::Input)
      detail::denseParamGrads<Scalar>(delta, x,
                                      {layer.weightGrad().data(), layer.outDim(), layer.inDim(), layer.outDim()},
                                      layer.biasGrad().data());
    if (k == 0 && what == Grads::Params)
      break;
    const detail::View<Scalar> dx = detail::live(input_grads_[k], batch);
    const detail::ConstView<Scalar> w{layer.weight().data(), layer.outDim(), layer.inDim(), layer.outDim()};
    if (k == 0)
    {
      detail::denseInputGrad<Scalar>(w, delta, dx);
      break;
    }
    // dx's top rows come out as layer k-1's delta (dL/dx times the derivative of layer k-1's activation, taken
    // from its output, the top rows of x); the side rows below stay dL/dside.
    const detail::ConstView<Scalar> y_prev{x.data, config_.sizes[k], batch, x.ld};
    detail::denseInputGrad<Scalar>(w, delta, dx, layers_[k - 1].activation(), y_prev);
    delta = {dx.data, config_.sizes[k], batch, dx.ld};
  }
  if (config_.side_input_dim > 0)
  {
    const Matrix<Scalar>& dx = input_grads_[config_.side_input_layer];
    detail::reserveColumns(side_grad_, config_.side_input_dim, batch);
    MatrixMap<Scalar>(side_grad_.data(), config_.side_input_dim, batch) =
        Eigen::Map<const Matrix<Scalar>, Eigen::Unaligned, Eigen::OuterStride<>>(
            dx.data() + config_.sizes[config_.side_input_layer], config_.side_input_dim, batch,
            Eigen::OuterStride<>(dx.rows()));
  }
  last_backward_ = what;
  has_backward_ = true;
  if (what == Grads::Params)
    return ConstMatrixMap<Scalar>(input_grads_[0].data(), inputDim(), 0);
  return detail::liveMap(input_grads_[0], batch);
}

template <typename Scalar>
ConstMatrixMap<Scalar> Mlp<Scalar>::sideInputGrad() const
{
  if (config_.side_input_dim == 0)
    throw InvalidArgument("Mlp::sideInputGrad: network " + config_.describe() + " has no side input");
  if (!has_backward_)
    throw InvalidArgument("Mlp::sideInputGrad: no backward() since the last forward()");
  return detail::liveMap(side_grad_, batch_);
}

template <typename Scalar>
ConstMatrixMap<Scalar> Mlp<Scalar>::output() const
{
  return ConstMatrixMap<Scalar>(output_.data(), outputDim(), batch_ < 0 ? 0 : batch_);
}

// ---- access ----

template <typename Scalar>
Dense<Scalar>& Mlp<Scalar>::layer(Index k)
{
  if (k < 0 || k >= numLayers())
    throw InvalidArgument("Mlp::layer: index " + std::to_string(k) + " out of range [0, " +
                          std::to_string(numLayers()) + ")");
  return layers_[k];
}

template <typename Scalar>
const Dense<Scalar>& Mlp<Scalar>::layer(Index k) const
{
  return const_cast<Mlp*>(this)->layer(k);
}

template <typename Scalar>
GaussianHead<Scalar>& Mlp<Scalar>::gaussianHead()
{
  if (config_.head != Head::Gaussian)
    throw InvalidArgument("Mlp::gaussianHead: network " + config_.describe() + " has no Gaussian head");
  return gaussian_;
}

template <typename Scalar>
const GaussianHead<Scalar>& Mlp<Scalar>::gaussianHead() const
{
  return const_cast<Mlp*>(this)->gaussianHead();
}

// ---- target-network helpers ----

template <typename Scalar>
void Mlp<Scalar>::requireSameArchitecture(const Mlp& other, const char* who) const
{
  if (other.config_ != config_)
    throw ShapeError(std::string("Mlp::") + who + ": architectures differ (" + other.config_.describe() + " vs " +
                     config_.describe() + ")");
}

template <typename Scalar>
void Mlp<Scalar>::copyFrom(const Mlp& other)
{
  requireSameArchitecture(other, "copyFrom");
  params_ = other.params_;  // same size: no reallocation, the layers stay bound
}

template <typename Scalar>
void Mlp<Scalar>::softUpdateFrom(const Mlp& other, Scalar tau)
{
  requireSameArchitecture(other, "softUpdateFrom");
  softUpdate(params(), other.params(), tau);
}

template <typename Scalar>
void Mlp<Scalar>::perturbFrom(const Mlp& other, double stddev, Rng& rng)
{
  requireSameArchitecture(other, "perturbFrom");
  addGaussianNoise(other.params(), stddev, rng, params());
}

// ---- serialization ----

template <typename Scalar>
void Mlp<Scalar>::save(BinaryWriter& out) const
{
  out.writeTag(kMlpTag);
  out.write<uint8_t>(sizeof(Scalar));
  writeConfig(out, config_);
  out.writeMatrix(params_);
}

template <typename Scalar>
void Mlp<Scalar>::load(BinaryReader& in)
{
  const MlpConfig file_config = readHeader<Scalar>(in);
  if (file_config != config_)
    in.fail("architecture mismatch: the data holds a " + file_config.describe() + " network, this one is " +
            config_.describe());
  Vector<Scalar> p(params_.size());
  in.readMatrix(p);
  params_ = p;  // same size: no reallocation, the layers stay bound
}

template <typename Scalar>
Mlp<Scalar> Mlp<Scalar>::fromReader(BinaryReader& in)
{
  Mlp net(readHeader<Scalar>(in));
  in.readMatrix(net.params_);
  return net;
}

template <typename Scalar>
void Mlp<Scalar>::saveFile(const std::string& path) const
{
  BinaryWriter w;
  save(w);
  writeFileAtomic(path, wrapContainer(kFileMagic, kFileVersion, kFileKind, w.buffer()));
}

template <typename Scalar>
void Mlp<Scalar>::loadFile(const std::string& path)
{
  const std::string payload = unwrapContainer(readFile(path), kFileMagic, kFileVersion, kFileKind, path);
  BinaryReader in(payload, path);
  const MlpConfig file_config = readHeader<Scalar>(in);
  if (file_config != config_)
    in.fail("architecture mismatch: the file holds a " + file_config.describe() + " network, this one is " +
            config_.describe());
  Vector<Scalar> p(params_.size());
  in.readMatrix(p);
  if (!in.atEnd())
    in.fail(std::to_string(in.remaining()) + " unexpected bytes after the network");
  params_ = p;
}

template <typename Scalar>
Mlp<Scalar> Mlp<Scalar>::fromFile(const std::string& path)
{
  const std::string payload = unwrapContainer(readFile(path), kFileMagic, kFileVersion, kFileKind, path);
  BinaryReader in(payload, path);
  Mlp net = fromReader(in);
  if (!in.atEnd())
    in.fail(std::to_string(in.remaining()) + " unexpected bytes after the network");
  return net;
}

template <typename Scalar>
void Mlp<Scalar>::zeroGrad()
{
  // All-bits-zero is +0.0 in IEEE 754.
  if (grads_.size() > 0)
    std::memset(grads_.data(), 0, static_cast<size_t>(grads_.size()) * sizeof(Scalar));
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace nn
}  // namespace snake_rl
