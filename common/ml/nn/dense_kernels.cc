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

#if !defined(GRACE_NN_HAVE_AVX2)
// Never called (UseAvx2() is false); defined so the library links.
namespace avx2 {
void DenseForward(const float*, const float*, const float*, float*, long, long, long) { std::abort(); }
void DenseBackward(const float*, const float*, const float*, float*, float*, float*, long, long, long) {
  std::abort();
}
}  // namespace avx2
#endif

}  // namespace grace::ml::nn::kernels
