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

namespace avx2 {
// y (out x n) = W (out x in) * x (in x n) + b (out).
void DenseForward(const float* w, const float* b, const float* x, float* y, long out, long in, long n);
// gw (out x in) = dy (out x n) * x^T; gb = rowsum(dy); dx (in x n) = W^T dy
// when dx is not null.
void DenseBackward(const float* w, const float* x, const float* dy, float* gw, float* gb, float* dx, long out,
                   long in, long n);
}  // namespace avx2

}  // namespace grace::ml::nn::kernels
