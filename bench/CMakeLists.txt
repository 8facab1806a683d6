# Google Benchmark binaries (built with -DGRACE_BENCHMARKS=ON, the default),
# one file per topic:
#   gate.cmake  gate_kernel_bench                  the SVM gate's RBF expansion
#   llm.cmake   llm_cache_bench, llm_score_bench   top-k cache, cached Score
#   nn.cmake    grace_bench_nn                     autoencoder vs PyTorch CPU
include(${CMAKE_CURRENT_SOURCE_DIR}/gate.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/llm.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/nn.cmake)
