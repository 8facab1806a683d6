# grace_bench_nn: the GRACE autoencoder in C++ (Eigen, float32) and in
# PyTorch CPU (bench/torch_bench.py, run by the binary as a subprocess) with
# the same weights, side by side, plus the ratios.
add_executable(grace_bench_nn ${CMAKE_CURRENT_SOURCE_DIR}/nn_bench.cc)
target_link_libraries(grace_bench_nn PRIVATE grace_ml_nn benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_definitions(grace_bench_nn PRIVATE
  GRACE_TORCH_BENCH_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/torch_bench.py")
