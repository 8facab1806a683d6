// Dense layers, activations and a sequential stack on Eigen, float32.
// Activations are stored column-per-sample (features x batch), so a layer is
// Y = W X + b with W shaped (out, in) exactly like torch.nn.Linear.weight.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "common/core/status.h"

namespace grace::ml::nn {

using Matrix = Eigen::MatrixXf;
using Vector = Eigen::VectorXf;

enum class Activation { kNone, kRelu, kSigmoid };
std::string_view ActivationName(Activation a);
StatusOr<Activation> ParseActivation(std::string_view name);

// Applies the activation in place.
void ApplyActivation(Activation a, Matrix& m);
// grad (dL/dy, in place -> dL/dx) given the activation's output y.
void ActivationBackward(Activation a, const Matrix& y, Matrix& grad);

// A view of one parameter tensor and its gradient, for the optimiser.
struct ParamRef {
  float* value;
  float* grad;
  Eigen::Index size;
  std::string name;
};

// Seeded generator shared by initialisation, shuffling and noise.
using Rng = std::mt19937_64;
// U(-bound, bound) with bound computed in double then cast, like torch.
float UniformFloat(Rng& rng, float bound);

class Dense {
 public:
  Dense() = default;
  Dense(int in, int out) { Resize(in, out); }
  void Resize(int in, int out);
  // PyTorch's default: kaiming_uniform_(a = sqrt(5)) on the weight, which
  // is U(-1/sqrt(in), 1/sqrt(in)), and the same bound for the bias.
  void InitTorchDefault(Rng& rng);

  int in() const { return static_cast<int>(weight.cols()); }
  int out() const { return static_cast<int>(weight.rows()); }
  // y = W x + b (y resized as needed).
  void Forward(const Matrix& x, Matrix& y) const;
  // The same product, position-independent (kernels::DenseForwardPerColumn):
  // column j of y depends only on column j of x, bit for bit.
  void Infer(const Matrix& x, Matrix& y) const;
  // Accumulates nothing: overwrites grad_weight/grad_bias from this batch.
  // dx (if not null) receives W^T dy.
  void Backward(const Matrix& x, const Matrix& dy, Matrix* dx);
  void AppendParams(std::vector<ParamRef>& out, const std::string& prefix);

  Matrix weight;  // (out, in)
  Vector bias;    // (out)
  Matrix grad_weight;
  Vector grad_bias;
};

// Dense layers, each followed by its activation. Keeps the activations of
// the last Forward for Backward (training only; not thread-safe). Infer is
// const and allocates its own buffers (thread-safe).
class Sequential {
 public:
  Sequential() = default;
  // widths = {in, h1, ..., out}; activations has widths.size()-1 entries.
  Sequential(const std::vector<int>& widths, const std::vector<Activation>& activations);

  void InitTorchDefault(Rng& rng);
  const Matrix& Forward(const Matrix& x);
  // dy is dL/d(output after activation); overwritten. Returns dL/dx when
  // want_dx, else an empty matrix reference.
  const Matrix& Backward(Matrix& dy, bool want_dx = true);
  void Infer(const Matrix& x, Matrix& y) const;

  void AppendParams(std::vector<ParamRef>& out, const std::string& prefix);
  int in() const { return layers_.empty() ? 0 : layers_.front().in(); }
  int out() const { return layers_.empty() ? 0 : layers_.back().out(); }
  std::vector<Dense>& layers() { return layers_; }
  const std::vector<Dense>& layers() const { return layers_; }
  const std::vector<Activation>& activations() const { return activations_; }
  const Matrix& output() const { return outputs_.back(); }

 private:
  std::vector<Dense> layers_;
  std::vector<Activation> activations_;
  const Matrix* input_ = nullptr;
  std::vector<Matrix> outputs_;  // post-activation per layer
  std::vector<Matrix> grads_;    // dL/d(input of layer i)
};

}  // namespace grace::ml::nn
