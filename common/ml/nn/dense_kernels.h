// The three products of a dense layer on raw column-major float buffers,
// in two builds: the portable one (the library's flags, SSE2 on x86-64) and
// one compiled with AVX2 + FMA (dense_kernels_avx2.cc) that is used when
// the CPU has both. The AVX2 build includes Eigen under a renamed namespace,
// so its template instances never mix with the SSE2 ones elsewhere in the
// program (same names, different code would break the one-definition rule).
//
// Results differ between the two builds only by float rounding (FMA and a
// different blocking order); GRACE_NN_KERNELS=portable forces the portable
// build (for reproducing numbers made on a CPU without AVX2).
#pragma once

#include <string_view>

namespace grace::ml::nn::kernels {

// "avx2-fma" or "portable": the build Dense uses in this process.
std::string_view Active();
bool UseAvx2();

// Position-independent forward products for inference: y (out x n) =
// W x + b where every element y(r, j) is the same chain of operations,
// acc = 0; acc = acc + W(r, k) x(k, j) for k = 0..in-1 in order; acc + b(r),
// whatever n, j and the buffers' alignment. A scene's answer then does not
// depend on its batch neighbours or its place in the batch (GEMM kernels
// round a column differently by which panel it falls in). Training keeps
// DenseForward (a GEMM: faster for its large batches; its rounding does not
// reach a served answer).
void DenseForwardPerColumn(const float* w, const float* b, const float* x, float* y, long out, long in, long n);

namespace avx2 {
// The same with fused multiply-adds (each step one rounding).
void DenseForwardPerColumn(const float* w, const float* b, const float* x, float* y, long out, long in, long n);
// y (out x n) = W (out x in) * x (in x n) + b (out).
void DenseForward(const float* w, const float* b, const float* x, float* y, long out, long in, long n);
// gw (out x in) = dy (out x n) * x^T; gb = rowsum(dy); dx (in x n) = W^T dy
// when dx is not null.
void DenseBackward(const float* w, const float* x, const float* dy, float* gw, float* gb, float* dx, long out,
                   long in, long n);
}  // namespace avx2

}  // namespace grace::ml::nn::kernels
