# grace_nn: Eigen networks (dense layers, losses, Adam, training loop), the
# GRACE autoencoder and its artifact, regression metrics, the score
# baselines and the Table II / III evaluations.
file(GLOB grace_nn_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nn/*.cc)
# The dense-layer products also in an AVX2 + FMA build, chosen at run time
# when the CPU has both (nn/dense_kernels.h; about 2-3x faster training).
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" GRACE_NN_COMPILER_HAS_AVX2)
set(grace_nn_avx2_source ${CMAKE_CURRENT_SOURCE_DIR}/nn/dense_kernels_avx2.cc)
if(GRACE_NN_COMPILER_HAS_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set_source_files_properties(${grace_nn_avx2_source} PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set(grace_nn_avx2 ON)
else()
  list(REMOVE_ITEM grace_nn_sources ${grace_nn_avx2_source})
  set(grace_nn_avx2 OFF)
endif()
add_library(grace_nn STATIC ${grace_nn_sources}
  ${CMAKE_CURRENT_SOURCE_DIR}/regression_metrics.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/grace_model.cc)
target_link_libraries(grace_nn PUBLIC Eigen3::Eigen grace_core grace_data nlohmann_json::nlohmann_json
                      spdlog::spdlog fmt::fmt)
if(grace_nn_avx2)
  target_compile_definitions(grace_nn PRIVATE GRACE_NN_HAVE_AVX2=1)
endif()
# Weak labels (per-cluster Table II) come from the gate's library.
if(TARGET grace_ml)
  target_link_libraries(grace_nn PUBLIC grace_ml)
  target_compile_definitions(grace_nn PUBLIC GRACE_NN_HAVE_WEAK_LABELS=1)
endif()
# Hot loops at -O3. Deliberately no -march=native: Eigen's heap alignment
# follows the instruction set (16 bytes for SSE2, 64 for AVX-512), so one
# library built with it frees other targets' matrices wrongly (crashes).
target_compile_options(grace_nn PRIVATE -O3)
