// Compiled with -mavx2 -mfma (common/ml/nn.cmake); called only when the CPU
// has both (kernels::UseAvx2). Eigen is included under a private namespace
// name: every Eigen symbol in this file is distinct from the portable
// instances in the rest of the program. Include nothing here that includes
// Eigen itself.
#define Eigen grace_nn_avx2_eigen
#include <Eigen/Core>

#include <immintrin.h>

#include <cmath>

#include "common/ml/nn/dense_kernels.h"

#if !defined(__AVX2__) || !defined(__FMA__)
#error "dense_kernels_avx2.cc must be compiled with -mavx2 -mfma"
#endif

namespace grace::ml::nn::kernels::avx2 {

using ConstMat = Eigen::Map<const Eigen::MatrixXf>;
using Mat = Eigen::Map<Eigen::MatrixXf>;

void DenseForward(const float* w, const float* b, const float* x, float* y, long out, long in, long n) {
  const ConstMat W(w, out, in), X(x, in, n);
  const Eigen::Map<const Eigen::VectorXf> B(b, out);
  Mat Y(y, out, n);
  Y.noalias() = W * X;
  Y.colwise() += B;
}

namespace {

// Rows [r, r + 8 * V) of NC consecutive columns starting at j: V x NC
// accumulators of 8 lanes, each lane one element's k-ordered FMA chain.
template <int V, int NC>
inline void Block(const float* w, const float* b, const float* x, float* y, long out, long in, long r, long j) {
  __m256 acc[NC][V];
  for (int c = 0; c < NC; ++c)
    for (int v = 0; v < V; ++v) acc[c][v] = _mm256_setzero_ps();
  for (long k = 0; k < in; ++k) {
    __m256 wk[V];
    for (int v = 0; v < V; ++v) wk[v] = _mm256_loadu_ps(w + k * out + r + 8 * v);
    for (int c = 0; c < NC; ++c) {
      const __m256 xk = _mm256_broadcast_ss(x + (j + c) * in + k);
      for (int v = 0; v < V; ++v) acc[c][v] = _mm256_fmadd_ps(wk[v], xk, acc[c][v]);
    }
  }
  for (int c = 0; c < NC; ++c)
    for (int v = 0; v < V; ++v)
      _mm256_storeu_ps(y + (j + c) * out + r + 8 * v, _mm256_add_ps(acc[c][v], _mm256_loadu_ps(b + r + 8 * v)));
}

// All rows of NC columns from j: blocks of 32 rows, then of 8, then one
// row at a time with the scalar FMA (the same rounding as a lane).
template <int NC>
inline void Columns(const float* w, const float* b, const float* x, float* y, long out, long in, long j) {
  long r = 0;
  for (; r + 32 <= out; r += 32) Block<4, NC>(w, b, x, y, out, in, r, j);
  for (; r + 8 <= out; r += 8) Block<1, NC>(w, b, x, y, out, in, r, j);
  for (; r < out; ++r) {
    for (int c = 0; c < NC; ++c) {
      const float* xj = x + (j + c) * in;
      float acc = 0.0f;
      for (long k = 0; k < in; ++k) acc = std::fma(w[k * out + r], xj[k], acc);
      y[(j + c) * out + r] = acc + b[r];
    }
  }
}

}  // namespace

void DenseForwardPerColumn(const float* w, const float* b, const float* x, float* y, long out, long in, long n) {
  long j = 0;
  for (; j + 2 <= n; j += 2) Columns<2>(w, b, x, y, out, in, j);
  for (; j < n; ++j) Columns<1>(w, b, x, y, out, in, j);
}

void DenseBackward(const float* w, const float* x, const float* dy, float* gw, float* gb, float* dx, long out,
                   long in, long n) {
  const ConstMat W(w, out, in), X(x, in, n), DY(dy, out, n);
  Mat GW(gw, out, in);
  Eigen::Map<Eigen::VectorXf> GB(gb, out);
  GW.noalias() = DY * X.transpose();
  // Column by column: every element summed in column order whatever the
  // buffers' alignment (Eigen's vectorised rowwise().sum() sums in another
  // order for the elements it peels off to reach a 32-byte boundary, and
  // the program's buffers are only 16-byte aligned, so results would
  // depend on addresses).
  GB.setZero();
  for (long j = 0; j < n; ++j) GB += DY.col(j);
  if (dx != nullptr) {
    Mat DX(dx, in, n);
    DX.noalias() = W.transpose() * DY;
  }
}

}  // namespace grace::ml::nn::kernels::avx2
