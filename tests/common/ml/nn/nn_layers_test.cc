// Gradient checks against central finite differences (in double, through a
// float network, so tolerances are relative ~1e-2), Adam against hand
// computation, schedulers, tensor serialisation.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "common/ml/nn/adam.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/dense_kernels.h"
#include "common/ml/nn/layers.h"
#include "common/ml/nn/losses.h"
#include "common/ml/nn/tensor_io.h"
#include "common/ml/nn/trainer.h"

namespace grace::ml::nn {
namespace {

Matrix RandomMatrix(int r, int c, Rng& rng, float scale = 1.0f) {
  Matrix m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = UniformFloat(rng, scale);
  return m;
}

// Checks analytic dL/dparam and dL/dinput of loss(seq(x)) = sum(w .* y).
void CheckSequentialGradients(Sequential& seq, const Matrix& x, Rng& rng) {
  const Matrix w = RandomMatrix(seq.out(), static_cast<int>(x.cols()), rng);
  auto loss = [&](const Matrix& in) {
    Matrix y;
    seq.Infer(in, y);
    return static_cast<double>((y.array() * w.array()).cast<double>().sum());
  };
  seq.Forward(x);
  Matrix dy = w;
  const Matrix dx = seq.Backward(dy, true);
  std::vector<ParamRef> params;
  seq.AppendParams(params, "seq");
  const float h = 1e-2f;
  for (const ParamRef& p : params) {
    for (Eigen::Index i = 0; i < p.size; i += std::max<Eigen::Index>(1, p.size / 7)) {
      const float saved = p.value[i];
      p.value[i] = saved + h;
      const double up = loss(x);
      p.value[i] = saved - h;
      const double down = loss(x);
      p.value[i] = saved;
      const double numeric = (up - down) / (2 * h);
      EXPECT_NEAR(p.grad[i], numeric, 2e-3 + 1e-2 * std::abs(numeric)) << p.name << "[" << i << "]";
    }
  }
  Matrix xp = x;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const float saved = xp.data()[i];
    xp.data()[i] = saved + h;
    const double up = loss(xp);
    xp.data()[i] = saved - h;
    const double down = loss(xp);
    xp.data()[i] = saved;
    const double numeric = (up - down) / (2 * h);
    EXPECT_NEAR(dx.data()[i], numeric, 2e-3 + 1e-2 * std::abs(numeric)) << "input[" << i << "]";
  }
}

TEST(DenseTest, ForwardIsWxPlusB) {
  Dense d(2, 3);
  d.weight << 1, 2, 3, 4, 5, 6;
  d.bias << 0.5, -1, 0;
  Matrix x(2, 1);
  x << 1, -1;
  Matrix y;
  d.Forward(x, y);
  EXPECT_FLOAT_EQ(y(0, 0), -0.5f);
  EXPECT_FLOAT_EQ(y(1, 0), -2.0f);
  EXPECT_FLOAT_EQ(y(2, 0), -1.0f);
}

// The AVX2 + FMA build of the dense products agrees with plain Eigen (in
// double) to float rounding, on shapes that are not multiples of the
// vector width, and the portable build is what GRACE_NN_KERNELS selects.
TEST(DenseKernelsTest, Avx2MatchesReferenceProducts) {
  if (!kernels::UseAvx2()) GTEST_SKIP() << "dense kernels: " << kernels::Active() << " (no AVX2 build or CPU support)";
  Rng rng(11);
  for (const auto [out, in, n] : {std::array<int, 3>{37, 129, 33}, {9, 64, 1}, {256, 64, 256}}) {
    const Matrix w = RandomMatrix(out, in, rng), x = RandomMatrix(in, n, rng), dy = RandomMatrix(out, n, rng);
    const Vector b = RandomMatrix(out, 1, rng);
    Matrix y(out, n), gw(out, in), dx(in, n);
    Vector gb(out);
    kernels::avx2::DenseForward(w.data(), b.data(), x.data(), y.data(), out, in, n);
    kernels::avx2::DenseBackward(w.data(), x.data(), dy.data(), gw.data(), gb.data(), dx.data(), out, in, n);
    const Eigen::MatrixXd wd = w.cast<double>(), xd = x.cast<double>(), dyd = dy.cast<double>();
    Eigen::MatrixXd y_ref = wd * xd;
    y_ref.colwise() += b.cast<double>();
    const double tol = 1e-5 * std::sqrt(static_cast<double>(std::max({in, n, out})));
    EXPECT_LT((y.cast<double>() - y_ref).cwiseAbs().maxCoeff(), tol) << out << "x" << in << "x" << n;
    EXPECT_LT((gw.cast<double>() - dyd * xd.transpose()).cwiseAbs().maxCoeff(), tol);
    EXPECT_LT((gb.cast<double>() - dyd.rowwise().sum()).cwiseAbs().maxCoeff(), tol);
    EXPECT_LT((dx.cast<double>() - wd.transpose() * dyd).cwiseAbs().maxCoeff(), tol);
    // No dx wanted: gradients still written.
    Matrix gw2 = Matrix::Zero(out, in);
    Vector gb2 = Vector::Zero(out);
    kernels::avx2::DenseBackward(w.data(), x.data(), dy.data(), gw2.data(), gb2.data(), nullptr, out, in, n);
    EXPECT_EQ(gw2, gw);
    EXPECT_EQ(gb2, gb);
  }
  EXPECT_EQ(kernels::Active(), "avx2-fma");
}

// Training must not depend on where buffers happen to be in memory: the
// AVX2 products give bit-identical results on buffers shifted by 4..28 bytes.
TEST(DenseKernelsTest, Avx2ResultsDoNotDependOnAlignment) {
  if (!kernels::UseAvx2()) GTEST_SKIP() << "dense kernels: " << kernels::Active();
  Rng rng(12);
  const int out = 37, in = 129, n = 32;
  const Matrix w = RandomMatrix(out, in, rng), x = RandomMatrix(in, n, rng), dy = RandomMatrix(out, n, rng);
  const Vector b = RandomMatrix(out, 1, rng);
  auto run = [&](int shift) {
    // Copies of every input and output at `shift` floats past a 64-byte boundary.
    std::vector<float> buf(8 * 4096 + 64);
    float* base = buf.data() + ((64 - reinterpret_cast<uintptr_t>(buf.data()) % 64) / sizeof(float)) % 16;
    float* p = base + shift;
    auto take = [&](const float* src, long size) {
      float* dst = p;
      if (src != nullptr) std::copy(src, src + size, dst);
      p += ((size + 15) / 16) * 16;
      return dst;
    };
    const float* W = take(w.data(), w.size());
    const float* B = take(b.data(), b.size());
    const float* X = take(x.data(), x.size());
    const float* DY = take(dy.data(), dy.size());
    float* Y = take(nullptr, out * n);
    float* GW = take(nullptr, out * in);
    float* GB = take(nullptr, out);
    float* DX = take(nullptr, in * n);
    kernels::avx2::DenseForward(W, B, X, Y, out, in, n);
    kernels::avx2::DenseBackward(W, X, DY, GW, GB, DX, out, in, n);
    std::vector<float> all(Y, Y + out * n);
    all.insert(all.end(), GW, GW + out * in);
    all.insert(all.end(), GB, GB + out);
    all.insert(all.end(), DX, DX + in * n);
    return all;
  };
  const auto aligned = run(0);
  for (int shift = 1; shift < 8; ++shift) EXPECT_EQ(run(shift), aligned) << "shift " << shift << " floats";
}

TEST(DenseTest, TorchDefaultInitBounds) {
  Rng rng(3);
  Dense d(16, 8);
  d.InitTorchDefault(rng);
  EXPECT_LE(d.weight.cwiseAbs().maxCoeff(), 0.25f);
  EXPECT_GT(d.weight.cwiseAbs().maxCoeff(), 0.2f);
  EXPECT_LE(d.bias.cwiseAbs().maxCoeff(), 0.25f);
  Rng again(3);
  Dense e(16, 8);
  e.InitTorchDefault(again);
  EXPECT_EQ(d.weight, e.weight) << "same seed, same weights";
}

TEST(GradientCheck, LinearLayer) {
  Rng rng(1);
  Sequential seq({5, 4}, {Activation::kNone});
  seq.InitTorchDefault(rng);
  CheckSequentialGradients(seq, RandomMatrix(5, 3, rng), rng);
}

TEST(GradientCheck, ReluLayer) {
  Rng rng(2);
  Sequential seq({6, 5}, {Activation::kRelu});
  seq.InitTorchDefault(rng);
  CheckSequentialGradients(seq, RandomMatrix(6, 4, rng), rng);
}

TEST(GradientCheck, SigmoidLayer) {
  Rng rng(3);
  Sequential seq({4, 3}, {Activation::kSigmoid});
  seq.InitTorchDefault(rng);
  CheckSequentialGradients(seq, RandomMatrix(4, 5, rng, 2.0f), rng);
}

TEST(GradientCheck, DeepStack) {
  Rng rng(4);
  Sequential seq({7, 8, 6, 3}, {Activation::kRelu, Activation::kRelu, Activation::kSigmoid});
  seq.InitTorchDefault(rng);
  CheckSequentialGradients(seq, RandomMatrix(7, 4, rng), rng);
}

// Numeric gradient of a scalar loss w.r.t. each element of pred.
template <typename F>
Matrix NumericGrad(Matrix pred, F loss) {
  Matrix g(pred.rows(), pred.cols());
  const float h = 1e-3f;
  for (Eigen::Index i = 0; i < pred.size(); ++i) {
    const float saved = pred.data()[i];
    pred.data()[i] = saved + h;
    const double up = loss(pred);
    pred.data()[i] = saved - h;
    const double down = loss(pred);
    pred.data()[i] = saved;
    g.data()[i] = static_cast<float>((up - down) / (2 * h));
  }
  return g;
}

TEST(GradientCheck, MseLoss) {
  Rng rng(5);
  const Matrix p = RandomMatrix(3, 4, rng), t = RandomMatrix(3, 4, rng);
  Matrix g;
  const double l = MseLoss(p, t, &g);
  EXPECT_NEAR(l, (p - t).squaredNorm() / 12.0, 1e-6);
  const Matrix n = NumericGrad(p, [&](const Matrix& q) { return MseLoss(q, t, nullptr); });
  EXPECT_LT((g - n).cwiseAbs().maxCoeff(), 2e-3);
}

TEST(GradientCheck, BceLoss) {
  Rng rng(6);
  Matrix p = RandomMatrix(3, 4, rng, 0.4f).array() + 0.5f;
  Matrix t = RandomMatrix(3, 4, rng, 0.5f).array() + 0.5f;
  Matrix g;
  BceLoss(p, t, &g);
  const Matrix n = NumericGrad(p, [&](const Matrix& q) { return BceLoss(q, t, nullptr); });
  EXPECT_LT((g - n).cwiseAbs().maxCoeff(), 5e-3);
  // Value: -mean(t log p + (1-t) log(1-p)).
  double ref = 0;
  for (Eigen::Index i = 0; i < p.size(); ++i)
    ref -= t.data()[i] * std::log(p.data()[i]) + (1 - t.data()[i]) * std::log(1 - p.data()[i]);
  EXPECT_NEAR(BceLoss(p, t, nullptr), ref / 12.0, 1e-6);
}

TEST(GradientCheck, BceThroughSigmoidMatchesChainRule) {
  Rng rng(7);
  const Matrix z = RandomMatrix(7, 3, rng, 3.0f), t = RandomMatrix(7, 3, rng, 0.5f).array() + 0.5f;
  Matrix p = z.array().logistic();
  Matrix g;
  BceLossThroughSigmoid(p, t, &g);
  const Matrix n = NumericGrad(z, [&](const Matrix& q) {
    Matrix pq = q.array().logistic();
    return BceLoss(pq, t, nullptr);
  });
  EXPECT_LT((g - n).cwiseAbs().maxCoeff(), 2e-3);
}

TEST(GradientCheck, BceClampsLogLikeTorch) {
  Matrix p(1, 2), t(1, 2);
  p << 0.0f, 1.0f;
  t << 1.0f, 0.0f;
  EXPECT_NEAR(BceLoss(p, t, nullptr), 100.0, 1e-9);
}

TEST(GradientCheck, GaussianKl) {
  Rng rng(8);
  const Matrix mu = RandomMatrix(4, 3, rng), lv = RandomMatrix(4, 3, rng);
  Matrix gm, gl;
  GaussianKl(mu, lv, &gm, &gl);
  const Matrix nm = NumericGrad(mu, [&](const Matrix& q) { return GaussianKl(q, lv, nullptr, nullptr); });
  const Matrix nl = NumericGrad(lv, [&](const Matrix& q) { return GaussianKl(mu, q, nullptr, nullptr); });
  EXPECT_LT((gm - nm).cwiseAbs().maxCoeff(), 2e-3);
  EXPECT_LT((gl - nl).cwiseAbs().maxCoeff(), 2e-3);
  EXPECT_NEAR(GaussianKl(Matrix::Zero(4, 3), Matrix::Zero(4, 3), nullptr, nullptr), 0.0, 1e-12);
}

// The whole autoencoder, GRACE and VAE: parameter gradients of TrainStep
// (lr 0 so nothing moves) against finite differences of the batch loss.
void CheckAutoencoderGradients(AeConfig config) {
  config.encoder = {6, 5};
  config.latent = 3;
  config.decoder = {5, 6};
  config.branch_width = 4;
  config.slots = 3;
  Autoencoder ae(config);
  Rng rng(11);
  ae.InitTorchDefault(rng);
  AeSamples s;
  const int n = 4;
  s.cond = Matrix(1, n);
  s.cond << 0, 1, 0, 1;
  s.s_in = RandomMatrix(3, n, rng, 0.5f).array() + 0.5f;
  s.e_in = RandomMatrix(7, n, rng, 0.5f).array() + 0.5f;
  s.s_target = RandomMatrix(3, n, rng, 0.5f).array() + 0.5f;
  s.e_target = RandomMatrix(7, n, rng, 0.5f).array() + 0.5f;
  std::vector<int> idx = {0, 1, 2, 3};
  auto params = ae.Params();
  AdamOptions opt;
  opt.lr = 0.0;
  opt.weight_decay = 0.0;
  Adam adam(params, opt);
  Rng step_rng(5);
  ae.TrainStep(s, idx, step_rng, adam);
  // Deterministic loss: VAE noise replayed from the same rng seed.
  auto loss = [&] {
    if (!config.variational) return ae.Loss(s);
    Rng r(5);
    AdamOptions zero;
    zero.lr = 0.0;
    zero.weight_decay = 0.0;
    std::vector<ParamRef> scratch_params = ae.Params();
    std::vector<std::vector<float>> grads;
    for (auto& p : scratch_params) grads.emplace_back(p.grad, p.grad + p.size);
    Adam a(scratch_params, zero);
    const double l = ae.TrainStep(s, idx, r, a);
    for (size_t i = 0; i < scratch_params.size(); ++i)
      std::copy(grads[i].begin(), grads[i].end(), scratch_params[i].grad);
    return l;
  };
  // Small step so no ReLU kink is crossed; the loss is summed in double.
  const float h = 2e-3f;
  int checked = 0;
  for (const ParamRef& p : params) {
    for (Eigen::Index i = 0; i < p.size; i += std::max<Eigen::Index>(1, p.size / 3)) {
      const float analytic = p.grad[i];
      const float saved = p.value[i];
      p.value[i] = saved + h;
      const double up = loss();
      p.value[i] = saved - h;
      const double down = loss();
      p.value[i] = saved;
      const double numeric = (up - down) / (2 * h);
      EXPECT_NEAR(analytic, numeric, 1e-3 + 2e-2 * std::abs(numeric)) << p.name << "[" << i << "]";
      ++checked;
    }
  }
  EXPECT_GT(checked, 40);
}

TEST(GradientCheck, GraceAutoencoder) {
  AeConfig c;
  c.score_output = Activation::kSigmoid;
  CheckAutoencoderGradients(c);
}

TEST(GradientCheck, GraceAutoencoderLinearScoreHead) {
  AeConfig c;
  c.score_output = Activation::kNone;
  CheckAutoencoderGradients(c);
}

TEST(GradientCheck, VariationalAutoencoder) {
  AeConfig c;
  c.explanations = false;
  c.variational = true;
  c.kl_weight = 0.1;
  CheckAutoencoderGradients(c);
}

TEST(AdamTest, MatchesHandComputedSteps) {
  // One scalar parameter, gradient g = 2p (loss p^2), with weight decay
  // as L2 added to the gradient; three steps by hand in double.
  Vector p(1), g(1);
  p << 1.0f;
  AdamOptions o;
  o.lr = 0.1;
  o.weight_decay = 0.5;
  Adam adam({{p.data(), g.data(), 1, "p"}}, o);
  double hp = 1.0, m = 0.0, v = 0.0;
  for (int t = 1; t <= 3; ++t) {
    g(0) = 2.0f * p(0);
    adam.Step();
    const double grad = 2.0 * hp + 0.5 * hp;
    m = 0.9 * m + 0.1 * grad;
    v = 0.999 * v + 0.001 * grad * grad;
    const double mhat = m / (1 - std::pow(0.9, t));
    const double vhat = v / (1 - std::pow(0.999, t));
    hp -= 0.1 * mhat / (std::sqrt(vhat) + 1e-8);
    EXPECT_NEAR(p(0), hp, 1e-5) << "step " << t;  // float state
  }
}

TEST(AdamTest, WeightDecayIsAddedToTheGradient) {
  // Zero gradient: only the decay term drives the step, so the first step
  // is -lr * sign(p) (AdamW would instead shrink p by lr * wd * p).
  Vector p(2), g(2);
  p << 2.0f, -3.0f;
  g.setZero();
  AdamOptions o;
  o.lr = 0.01;
  o.weight_decay = 1e-2;
  Adam adam({{p.data(), g.data(), 2, "p"}}, o);
  adam.Step();
  EXPECT_NEAR(p(0), 2.0 - 0.01, 1e-6);
  EXPECT_NEAR(p(1), -3.0 + 0.01, 1e-6);
}

TEST(SchedulerTest, ReduceLrOnPlateauAfterPatience) {
  ReduceLrOnPlateau s(0.3, 2);
  double lr = 1.0;
  lr = s.Step(1.0, lr);  // best
  lr = s.Step(1.0, lr);  // bad 1
  lr = s.Step(1.0, lr);  // bad 2
  EXPECT_DOUBLE_EQ(lr, 1.0);
  lr = s.Step(1.0, lr);  // bad 3 > patience
  EXPECT_DOUBLE_EQ(lr, 0.3);
  lr = s.Step(0.5, lr);  // improvement resets
  lr = s.Step(0.49999, lr);  // within rel threshold 1e-4: not an improvement
  lr = s.Step(0.5, lr);
  EXPECT_DOUBLE_EQ(lr, 0.3);
  lr = s.Step(0.5, lr);
  EXPECT_NEAR(lr, 0.09, 1e-12);
}

TEST(SchedulerTest, EarlyStoppingMinDelta) {
  EarlyStopping e(3, 0.1);
  EXPECT_TRUE(e.Update(1.0));
  EXPECT_FALSE(e.Update(0.95));  // not better by more than 0.1
  EXPECT_TRUE(e.Update(0.8));
  EXPECT_FALSE(e.Update(0.8));
  EXPECT_FALSE(e.Update(0.79));
  EXPECT_FALSE(e.should_stop());
  EXPECT_FALSE(e.Update(0.75));
  EXPECT_TRUE(e.should_stop());
  EXPECT_DOUBLE_EQ(e.best(), 0.8);
}

TEST(SaltAndPepperTest, RateAndValues) {
  Rng rng(9);
  Matrix m = Matrix::Constant(9, 2000, 0.5f);
  SaltAndPepper(m, 0.2, rng);
  const double changed = (m.array() != 0.5f).cast<double>().mean();
  EXPECT_NEAR(changed, 0.2, 0.01);
  const double ones = (m.array() == 1.0f).cast<double>().mean();
  EXPECT_NEAR(ones, 0.1, 0.01);
}

TEST(TensorIoTest, Base64RoundTrip) {
  const std::string s = "any carnal pleas";
  for (size_t n = 0; n <= s.size(); ++n) {
    const std::string enc = Base64Encode(reinterpret_cast<const unsigned char*>(s.data()), n);
    auto dec = Base64Decode(enc);
    ASSERT_TRUE(dec.ok());
    EXPECT_EQ(std::string(dec->begin(), dec->end()), s.substr(0, n));
  }
  EXPECT_EQ(Base64Encode(reinterpret_cast<const unsigned char*>("Man"), 3), "TWFu");
  EXPECT_FALSE(Base64Decode("TWF").ok());
  EXPECT_FALSE(Base64Decode("T!Fu").ok());
}

TEST(TensorIoTest, ShapeMismatchIsDataLoss) {
  Matrix m = Matrix::Random(3, 2);
  const auto j = TensorToJson("w", m.data(), 3, 2);
  Matrix back(3, 2);
  ASSERT_TRUE(TensorFromJson(j, "w", back.data(), 3, 2).ok());
  EXPECT_EQ(back, m);
  const Status bad = TensorFromJson(j, "w", back.data(), 2, 3);
  EXPECT_EQ(bad.code(), StatusCode::kDataLoss);
  EXPECT_NE(bad.message().find("shape"), std::string::npos);
}

TEST(ShuffleTest, SeededPermutation) {
  std::vector<int> a(50), b(50);
  std::iota(a.begin(), a.end(), 0);
  b = a;
  Rng r1(4), r2(4);
  Shuffle(a, r1);
  Shuffle(b, r2);
  EXPECT_EQ(a, b);
  std::vector<int> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 50; ++i) EXPECT_EQ(sorted[i], i);
  EXPECT_NE(a, sorted);
}

// Dense::Infer is position-independent: column j of the output depends on
// column j of the input only, bit for bit, whatever the batch size and the
// column's place (issue 14, point 4); and it is the same product as
// Forward up to float rounding.
TEST(DenseInfer, ColumnsDoNotDependOnTheirNeighbours) {
  Rng rng(21);
  for (auto [in, out] : {std::pair{129, 256}, {256, 64}, {64, 9}, {33, 7}, {5, 3}}) {
    Dense d(in, out);
    d.InitTorchDefault(rng);
    const Matrix x = RandomMatrix(in, 23, rng);
    std::vector<Matrix> alone;
    for (int j = 0; j < x.cols(); ++j) {
      Matrix y;
      d.Infer(x.col(j), y);
      alone.push_back(y);
    }
    for (int n : {2, 3, 7, 23}) {
      for (int start = 0; start + n <= x.cols(); start += n) {
        Matrix y;
        d.Infer(x.middleCols(start, n), y);
        for (int j = 0; j < n; ++j) {
          EXPECT_TRUE((y.col(j).array() == alone[start + j].col(0).array()).all())
              << in << "x" << out << " n " << n << " col " << j;
        }
      }
    }
    Matrix f, g;
    d.Forward(x, f);
    d.Infer(x, g);
    EXPECT_LT((f - g).cwiseAbs().maxCoeff(), 1e-4f) << in << "x" << out;
  }
}

// The AVX2 inference product is, element by element, the chain its
// contract names (kernels::DenseForwardPerColumn): acc = 0, acc = fma(W(r,
// k), x(k, j), acc) for k in order, acc + b(r), here in scalar std::fma
// (one rounding each, as a lane's FMA), bit for bit. Row counts cover the
// 32- and 8-row blocks and every leftover count 1..7 (lanes across columns),
// column counts every partial group of 8 and of 32 columns.
TEST(DenseKernelsTest, Avx2PerColumnIsTheScalarFmaChainBitForBit) {
  if (!kernels::UseAvx2()) GTEST_SKIP() << "dense kernels: " << kernels::Active();
  Rng rng(23);
  for (int out : {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 16, 17, 31, 33, 39, 41}) {
    for (int in : {1, 7, 64}) {
      for (int n : {1, 2, 7, 8, 9, 20, 31, 32, 33, 70}) {
        const Matrix w = RandomMatrix(out, in, rng), x = RandomMatrix(in, n, rng);
        const Vector b = RandomMatrix(out, 1, rng);
        Matrix y = Matrix::Constant(out, n, -7.0f);
        kernels::avx2::DenseForwardPerColumn(w.data(), b.data(), x.data(), y.data(), out, in, n);
        int wrong = 0;
        for (int j = 0; j < n; ++j) {
          for (int r = 0; r < out; ++r) {
            float acc = 0.0f;
            for (int k = 0; k < in; ++k) acc = std::fma(w(r, k), x(k, j), acc);
            if (y(r, j) != acc + b(r)) ++wrong;
          }
        }
        EXPECT_EQ(wrong, 0) << out << "x" << in << " n " << n;
      }
    }
  }
}

}  // namespace
}  // namespace grace::ml::nn
