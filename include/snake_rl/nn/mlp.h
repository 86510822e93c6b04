// The network every agent uses: a multilayer perceptron of any depth whose parameters and gradients live
// in ONE flat vector each (layers are views into them), optionally with
//  - a side input joining the input of one layer (the DDPG critic: the action enters at the second layer),
//  - a dueling Q head (DQN) or a Gaussian head's log-std parameters (PPO) built in.
// Batched, one sample per column. forward() keeps what backward() needs; after the first call with a given
// batch size neither allocates (workspaces grow to the largest batch seen and are reused).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/nn/activation.h"
#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/gaussian_head.h"
#include "snake_rl/nn/init.h"
#include "snake_rl/nn/types.h"

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace nn
{
enum class Head
{
  Plain,     // the last layer's output, through MlpConfig::output
  Dueling,   // the last layer is a dueling head: sizes.back() actions, Q = V + A - mean(A) (output must be Identity)
  Gaussian,  // the output is a Gaussian policy's mean; sizes.back() log-std parameters follow the layers
};

std::string headName(Head head);

struct MlpConfig
{
  std::vector<Index> sizes;                  // {input, hidden..., output}: at least two entries, all positive
  Activation hidden = Activation::Relu;      // after every layer but the last
  Activation output = Activation::Identity;  // after the last layer (tanh for a DDPG actor)
  Head head = Head::Plain;
  Index side_input_dim = 0;    // rows of a second input, 0 for none
  Index side_input_layer = 1;  // the layer whose input gets the side rows appended (below)

  /// Throws ShapeError for bad sizes or a side input that joins no layer (naming the entry), InvalidArgument
  /// for a dueling head with a non-identity output.
  void validate() const;
  /// Number of Dense layers (the dueling head counts as one).
  Index numLayers() const { return static_cast<Index>(sizes.size()) - 1; }
  /// "4-64-64-2 relu/identity", plus " dueling", " gaussian", " side 1@1".
  std::string describe() const;
  bool operator==(const MlpConfig& other) const;
  bool operator!=(const MlpConfig& other) const { return !(*this == other); }
};

template <typename Scalar>
class Mlp
{
public:
  /// Parameters start at zero (call initialize()); throws as MlpConfig::validate().
  explicit Mlp(MlpConfig config);
  /// Built and initialized from `rng`.
  Mlp(MlpConfig config, const InitConfig& init, Rng& rng);

  /// Copies parameters and gradients (layers are rebound to the copy's own storage; workspaces are not
  /// copied). `Mlp target = online;` makes a target network.
  Mlp(const Mlp& other);
  Mlp& operator=(const Mlp& other);
  Mlp(Mlp&& other) noexcept;
  Mlp& operator=(Mlp&& other) noexcept;
  ~Mlp() = default;

  const MlpConfig& config() const { return config_; }
  Index inputDim() const { return config_.sizes.front(); }
  Index outputDim() const { return config_.sizes.back(); }
  Index sideInputDim() const { return config_.side_input_dim; }
  Index numLayers() const { return static_cast<Index>(layers_.size()); }
  Index numParams() const { return params_.size(); }

  /// Re-draws all weights and biases from `rng` (layer by layer, weights then bias; log-std set to
  /// init.log_std). The hidden layers use init.hidden_gain, the last layer init.output_gain.
  void initialize(const InitConfig& init, Rng& rng);

  /// Output (outputDim() x batch) for input (inputDim() x batch); Q for a dueling head, the mean for a
  /// Gaussian one. The overload with a side input (sideInputDim() x batch) is required when the config has
  /// one. The result views an internal buffer, valid until the next forward(). Throws ShapeError naming the
  /// layer and sizes.
  ConstMatrixMap<Scalar> forward(const MatrixCRef<Scalar>& input);
  ConstMatrixMap<Scalar> forward(const MatrixCRef<Scalar>& input, const MatrixCRef<Scalar>& side_input);

  /// Backpropagates dL/doutput (outputDim() x batch) through the last forward(). Parameter gradients are
  /// ACCUMULATED (+=) into grads() unless `what` is Grads::Input; returns dL/dinput (inputDim() x batch),
  /// empty with Grads::Params. Throws ShapeError unless grad_output matches the last output.
  ConstMatrixMap<Scalar> backward(const MatrixCRef<Scalar>& grad_output, Grads what = Grads::All);
  /// dL/dside_input (sideInputDim() x batch) of the last backward() (dQ/da for the DDPG actor).
  ConstMatrixMap<Scalar> sideInputGrad() const;
  /// The last forward()'s output.
  ConstMatrixMap<Scalar> output() const;

  /// The flat vectors: layer 0's W (out x in, column-major) and b, layer 1's, ..., then the Gaussian
  /// head's log-std. Writable elements, fixed size.
  VectorMap<Scalar> params() { return VectorMap<Scalar>(params_.data(), params_.size()); }
  ConstVectorMap<Scalar> params() const { return ConstVectorMap<Scalar>(params_.data(), params_.size()); }
  VectorMap<Scalar> grads() { return VectorMap<Scalar>(grads_.data(), grads_.size()); }
  ConstVectorMap<Scalar> grads() const { return ConstVectorMap<Scalar>(grads_.data(), grads_.size()); }
  /// grads() = 0 (one memset: the C library's widest stores, whatever this library was compiled for).
  void zeroGrad();

  Dense<Scalar>& layer(Index k);
  const Dense<Scalar>& layer(Index k) const;
  /// The log-std parameters of a Head::Gaussian network; throws InvalidArgument for other heads.
  GaussianHead<Scalar>& gaussianHead();
  const GaussianHead<Scalar>& gaussianHead() const;

  /// Parameters only. Throw ShapeError unless both networks have the same architecture.
  void copyFrom(const Mlp& other);
  /// params = tau * other + (1 - tau) * params (target networks).
  void softUpdateFrom(const Mlp& other, Scalar tau);
  /// params = other + stddev * N(0, 1), drawn from `rng` in parameter order (parameter-space noise).
  void perturbFrom(const Mlp& other, double stddev, Rng& rng);

  /// Architecture and parameters (bit-exact).
  void save(BinaryWriter& out) const;
  /// Reads what save() wrote into this network. Throws SerializationError naming both architectures if they
  /// differ (or the scalar type does), and leaves the network untouched.
  void load(BinaryReader& in);
  /// A network of whatever architecture `in` holds.
  static Mlp fromReader(BinaryReader& in);

  /// The same through a checked container file (magic kFileMagic, version kFileVersion, kind "network"),
  /// written atomically. Throws IoError / SerializationError naming the path.
  void saveFile(const std::string& path) const;
  void loadFile(const std::string& path);
  static Mlp fromFile(const std::string& path);

  static constexpr const char* kFileMagic = "SNAKERL1";
  static constexpr uint32_t kFileVersion = 1;
  static constexpr const char* kFileKind = "network";

private:
  void build();
  void bindAll();
  void requireSameArchitecture(const Mlp& other, const char* who) const;
  ConstMatrixMap<Scalar> forwardImpl(const MatrixCRef<Scalar>& input, const MatrixCRef<Scalar>* side_input);

  MlpConfig config_;
  std::vector<Dense<Scalar>> layers_;
  std::vector<Index> offsets_;  // start of each layer's parameters in the flat vectors
  GaussianHead<Scalar> gaussian_;
  Vector<Scalar> params_;
  Vector<Scalar> grads_;

  // Workspaces, (rows x capacity); the leading batch_ columns are live.
  std::vector<Matrix<Scalar>> inputs_;       // [k]: layer k's input (in_k x .); the side rows sit at the bottom
  Matrix<Scalar> output_;                    // (outputDim() x .)
  Matrix<Scalar> streams_;                   // dueling: ((1 + n) x .) before combining
  Matrix<Scalar> top_delta_;                 // the last layer's dL/dpre-activation
  std::vector<Matrix<Scalar>> input_grads_;  // [k]: dL/d(layer k's input); the top rows become layer k-1's delta
  Matrix<Scalar> side_grad_;                 // (side_input_dim x .)
  Index batch_ = -1;                         // of the last forward(), -1 before the first
  Grads last_backward_ = Grads::Params;      // what the last backward() computed
  bool has_backward_ = false;
};

}  // namespace nn
}  // namespace snake_rl
