#include "common/ml/nn/dense_kernels.h"

#include <cstdlib>
#include <string>

namespace grace::ml::nn::kernels {

namespace {
bool DetectAvx2() {
#if defined(GRACE_NN_HAVE_AVX2) && (defined(__x86_64__) || defined(__i386__))
  if (const char* env = std::getenv("GRACE_NN_KERNELS"); env != nullptr && std::string(env) == "portable")
    return false;
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}
}  // namespace

bool UseAvx2() {
  static const bool use = DetectAvx2();
  return use;
}

std::string_view Active() { return UseAvx2() ? "avx2-fma" : "portable"; }

void DenseForwardPerColumn(const float* w, const float* b, const float* x, float* y, long out, long in, long n) {
  // The inner loop runs over rows: each element's own operations stay in k
  // order whether the compiler vectorises it or not (no reassociation, and
  // this build has no FMA to contract into).
  for (long j = 0; j < n; ++j) {
    const float* xj = x + j * in;
    float* yj = y + j * out;
    for (long r = 0; r < out; ++r) yj[r] = 0.0f;
    for (long k = 0; k < in; ++k) {
      const float xk = xj[k];
      const float* wk = w + k * out;
      for (long r = 0; r < out; ++r) yj[r] += wk[r] * xk;
    }
    for (long r = 0; r < out; ++r) yj[r] += b[r];
  }
}

#if !defined(GRACE_NN_HAVE_AVX2)
// Never called (UseAvx2() is false); defined so the library links.
namespace avx2 {
void DenseForward(const float*, const float*, const float*, float*, long, long, long) { std::abort(); }
void DenseForwardPerColumn(const float*, const float*, const float*, float*, long, long, long) { std::abort(); }
void DenseBackward(const float*, const float*, const float*, float*, float*, float*, long, long, long) {
  std::abort();
}
}  // namespace avx2
#endif

}  // namespace grace::ml::nn::kernels
