// Compiled with -mavx2 -mfma (common/ml/nn.cmake); called only when the CPU
// has both (kernels::UseAvx2). Eigen is included under a private namespace
// name: every Eigen symbol in this file is distinct from the portable
// instances in the rest of the program. Include nothing here that includes
// Eigen itself.
#define Eigen grace_nn_avx2_eigen
#include <Eigen/Core>

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <vector>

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

// Rows [0, rows) (a multiple of 8) of NC columns from j: blocks of 32 rows,
// then of 8.
template <int NC>
inline void Columns(const float* w, const float* b, const float* x, float* y, long out, long in, long rows, long j) {
  long r = 0;
  for (; r + 32 <= rows; r += 32) Block<4, NC>(w, b, x, y, out, in, r, j);
  for (; r + 8 <= rows; r += 8) Block<1, NC>(w, b, x, y, out, in, r, j);
}

// The rows below a multiple of 8 (a 9-row head's last row, all of a 7-row
// one), with the lanes across columns instead: R rows of G x 8 columns
// from j, each lane one element's k-ordered FMA chain as in Block (and as
// a scalar std::fma chain; an FMA rounds once whichever unit runs it).
// xt holds the columns k-major, xt[(k * G + g) * 8 + c] = x(k, j + 8g + c),
// zero in lanes past the last column (computed, never stored).
template <int R, int G>
inline void LaneBlock(const float* w, const float* b, const float* xt, float* y, long out, long in, long r, long j,
                      long cols) {
  __m256 acc[G][R];
  for (int g = 0; g < G; ++g)
    for (int q = 0; q < R; ++q) acc[g][q] = _mm256_setzero_ps();
  for (long k = 0; k < in; ++k) {
    __m256 xk[G];
    for (int g = 0; g < G; ++g) xk[g] = _mm256_loadu_ps(xt + (k * G + g) * 8);
    for (int q = 0; q < R; ++q) {
      const __m256 wk = _mm256_broadcast_ss(w + k * out + r + q);
      for (int g = 0; g < G; ++g) acc[g][q] = _mm256_fmadd_ps(wk, xk[g], acc[g][q]);
    }
  }
  alignas(32) float lanes[8];
  for (int g = 0; g < G; ++g) {
    for (int q = 0; q < R; ++q) {
      _mm256_store_ps(lanes, _mm256_add_ps(acc[g][q], _mm256_broadcast_ss(b + r + q)));
      for (long c = 0; c < 8 && 8 * g + c < cols; ++c) y[(j + 8 * g + c) * out + r + q] = lanes[c];
    }
  }
}

template <int G>
inline void LaneRows(const float* w, const float* b, const float* xt, float* y, long out, long in, long r0, long j,
                     long cols) {
  // At most 3 rows a pass: G x R accumulators and G inputs fit the 16
  // ymm registers.
  long r = r0;
  for (; r + 3 <= out; r += 3) LaneBlock<3, G>(w, b, xt, y, out, in, r, j, cols);
  if (out - r == 2) LaneBlock<2, G>(w, b, xt, y, out, in, r, j, cols);
  if (out - r == 1) LaneBlock<1, G>(w, b, xt, y, out, in, r, j, cols);
}

void LeftoverRows(const float* w, const float* b, const float* x, float* y, long out, long in, long n, long r0) {
  constexpr long kMaxGroups = 4;
  thread_local std::vector<float> xt;
  xt.resize(static_cast<size_t>(in * 8 * kMaxGroups));
  for (long j = 0; j < n; j += 8 * kMaxGroups) {
    const long cols = std::min(n - j, 8 * kMaxGroups);
    const long groups = (cols + 7) / 8;
    float* t = xt.data();
    for (long k = 0; k < in; ++k) {
      for (long c = 0; c < groups * 8; ++c) {
        t[(k * groups + c / 8) * 8 + c % 8] = c < cols ? x[(j + c) * in + k] : 0.0f;
      }
    }
    switch (groups) {
      case 1: LaneRows<1>(w, b, t, y, out, in, r0, j, cols); break;
      case 2: LaneRows<2>(w, b, t, y, out, in, r0, j, cols); break;
      case 3: LaneRows<3>(w, b, t, y, out, in, r0, j, cols); break;
      default: LaneRows<4>(w, b, t, y, out, in, r0, j, cols); break;
    }
  }
}

}  // namespace

void DenseForwardPerColumn(const float* w, const float* b, const float* x, float* y, long out, long in, long n) {
  const long rows = out - out % 8;
  if (rows > 0) {
    long j = 0;
    for (; j + 2 <= n; j += 2) Columns<2>(w, b, x, y, out, in, rows, j);
    for (; j < n; ++j) Columns<1>(w, b, x, y, out, in, rows, j);
  }
  if (rows < out) LeftoverRows(w, b, x, y, out, in, n, rows);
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
