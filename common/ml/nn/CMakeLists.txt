# grace_ml_nn: Eigen networks (dense layers, losses, Adam, training loop),
# the autoencoder family and the score MLP, and the GRACE model with its
# artifact (what the autoencoder service serves).
set(grace_ml_nn_sources
  adam.cc
  autoencoder.cc
  dense_kernels.cc
  grace_model.cc
  layers.cc
  losses.cc
  mlp.cc
  tensor_io.cc
  trainer.cc
  whatif.cc
  answer_calibration.cc)
# The dense-layer products also in an AVX2 + FMA build, chosen at run time
# when the CPU has both (dense_kernels.h; about 2-3x faster training). A real
# option: the compiler or the processor may lack it.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" GRACE_NN_COMPILER_HAS_AVX2)
if(GRACE_NN_COMPILER_HAS_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set_source_files_properties(dense_kernels_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  list(APPEND grace_ml_nn_sources dense_kernels_avx2.cc)
  set(grace_nn_avx2 ON)
else()
  set(grace_nn_avx2 OFF)
endif()
add_library(grace_ml_nn STATIC ${grace_ml_nn_sources})
target_link_libraries(grace_ml_nn PUBLIC Eigen3::Eigen grace_core nlohmann_json::nlohmann_json)
if(grace_nn_avx2)
  target_compile_definitions(grace_ml_nn PRIVATE GRACE_NN_HAVE_AVX2=1)
endif()
# Hot loops at -O3. Deliberately no -march=native: Eigen's heap alignment
# follows the instruction set (16 bytes for SSE2, 64 for AVX-512), so one
# library built with it frees other targets' matrices wrongly (crashes).
target_compile_options(grace_ml_nn PRIVATE -O3)
