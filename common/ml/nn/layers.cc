#include "common/ml/nn/layers.h"

#include <cmath>

#include "common/ml/nn/dense_kernels.h"

namespace grace::ml::nn {

std::string_view ActivationName(Activation a) {
  switch (a) {
    case Activation::kNone: return "linear";
    case Activation::kRelu: return "relu";
    case Activation::kSigmoid: return "sigmoid";
  }
  return "linear";
}

StatusOr<Activation> ParseActivation(std::string_view name) {
  if (name == "linear" || name == "none") return Activation::kNone;
  if (name == "relu") return Activation::kRelu;
  if (name == "sigmoid") return Activation::kSigmoid;
  return InvalidArgument("unknown activation '" + std::string(name) + "' (linear, relu, sigmoid)");
}

void ApplyActivation(Activation a, Matrix& m) {
  switch (a) {
    case Activation::kNone: break;
    case Activation::kRelu: m = m.cwiseMax(0.0f); break;
    case Activation::kSigmoid:
      // 1 / (1 + exp(-x)); Eigen's logistic is vectorised and stable.
      m = m.array().logistic();
      break;
  }
}

void ActivationBackward(Activation a, const Matrix& y, Matrix& grad) {
  switch (a) {
    case Activation::kNone: break;
    case Activation::kRelu: grad = (y.array() > 0.0f).select(grad, 0.0f); break;
    case Activation::kSigmoid: grad.array() *= y.array() * (1.0f - y.array()); break;
  }
}

float UniformFloat(Rng& rng, float bound) {
  // 53 random bits -> [0,1); deterministic across platforms (unlike
  // std::uniform_real_distribution, whose algorithm is unspecified).
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return static_cast<float>((2.0 * u - 1.0) * bound);
}

void Dense::Resize(int in, int out) {
  weight = Matrix::Zero(out, in);
  bias = Vector::Zero(out);
  grad_weight = Matrix::Zero(out, in);
  grad_bias = Vector::Zero(out);
}

void Dense::InitTorchDefault(Rng& rng) {
  const float bound = static_cast<float>(1.0 / std::sqrt(static_cast<double>(in())));
  // Row-major order over (out, in), as torch fills weight.
  for (int r = 0; r < weight.rows(); ++r)
    for (int c = 0; c < weight.cols(); ++c) weight(r, c) = UniformFloat(rng, bound);
  for (int r = 0; r < bias.size(); ++r) bias(r) = UniformFloat(rng, bound);
}

void Dense::Forward(const Matrix& x, Matrix& y) const {
  y.resize(weight.rows(), x.cols());
  if (kernels::UseAvx2()) {
    kernels::avx2::DenseForward(weight.data(), bias.data(), x.data(), y.data(), weight.rows(), weight.cols(), x.cols());
    return;
  }
  y.noalias() = weight * x;
  y.colwise() += bias;
}

void Dense::Infer(const Matrix& x, Matrix& y) const {
  y.resize(weight.rows(), x.cols());
  if (kernels::UseAvx2()) {
    kernels::avx2::DenseForwardPerColumn(weight.data(), bias.data(), x.data(), y.data(), weight.rows(), weight.cols(),
                                         x.cols());
  } else {
    kernels::DenseForwardPerColumn(weight.data(), bias.data(), x.data(), y.data(), weight.rows(), weight.cols(),
                                   x.cols());
  }
}

void Dense::Backward(const Matrix& x, const Matrix& dy, Matrix* dx) {
  if (kernels::UseAvx2()) {
    if (dx != nullptr) dx->resize(weight.cols(), dy.cols());
    kernels::avx2::DenseBackward(weight.data(), x.data(), dy.data(), grad_weight.data(), grad_bias.data(),
                                 dx != nullptr ? dx->data() : nullptr, weight.rows(), weight.cols(), dy.cols());
    return;
  }
  grad_weight.noalias() = dy * x.transpose();
  grad_bias.noalias() = dy.rowwise().sum();
  if (dx != nullptr) {
    dx->resize(weight.cols(), dy.cols());
    dx->noalias() = weight.transpose() * dy;
  }
}

void Dense::AppendParams(std::vector<ParamRef>& out, const std::string& prefix) {
  out.push_back({weight.data(), grad_weight.data(), weight.size(), prefix + ".weight"});
  out.push_back({bias.data(), grad_bias.data(), bias.size(), prefix + ".bias"});
}

Sequential::Sequential(const std::vector<int>& widths, const std::vector<Activation>& activations)
    : activations_(activations) {
  for (size_t i = 0; i + 1 < widths.size(); ++i) layers_.emplace_back(widths[i], widths[i + 1]);
  activations_.resize(layers_.size(), Activation::kNone);
  outputs_.resize(layers_.size());
  grads_.resize(layers_.size());
}

void Sequential::InitTorchDefault(Rng& rng) {
  for (auto& l : layers_) l.InitTorchDefault(rng);
}

const Matrix& Sequential::Forward(const Matrix& x) {
  input_ = &x;
  const Matrix* in = &x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    layers_[i].Forward(*in, outputs_[i]);
    ApplyActivation(activations_[i], outputs_[i]);
    in = &outputs_[i];
  }
  return outputs_.back();
}

const Matrix& Sequential::Backward(Matrix& dy, bool want_dx) {
  Matrix* grad = &dy;
  for (size_t k = layers_.size(); k-- > 0;) {
    ActivationBackward(activations_[k], outputs_[k], *grad);
    const Matrix& x = k == 0 ? *input_ : outputs_[k - 1];
    const bool need_dx = k > 0 || want_dx;
    layers_[k].Backward(x, *grad, need_dx ? &grads_[k] : nullptr);
    grad = &grads_[k];
  }
  if (!want_dx) grads_[0].resize(0, 0);
  return grads_[0];
}

void Sequential::Infer(const Matrix& x, Matrix& y) const {
  Matrix buffers[2];
  const Matrix* in = &x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    Matrix& out = (i + 1 == layers_.size()) ? y : buffers[i % 2];
    layers_[i].Infer(*in, out);
    ApplyActivation(activations_[i], out);
    in = &out;
  }
}

void Sequential::AppendParams(std::vector<ParamRef>& out, const std::string& prefix) {
  for (size_t i = 0; i < layers_.size(); ++i) layers_[i].AppendParams(out, prefix + "." + std::to_string(i));
}

}  // namespace grace::ml::nn
