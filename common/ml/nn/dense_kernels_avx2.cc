// Compiled with -mavx2 -mfma (common/ml/nn.cmake); called only when the CPU
// has both (kernels::UseAvx2). Eigen is included under a private namespace
// name: every Eigen symbol in this file is distinct from the portable
// instances in the rest of the program. Include nothing here that includes
// Eigen itself.
#define Eigen grace_nn_avx2_eigen
#include <Eigen/Core>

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
