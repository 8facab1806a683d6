# gate: the SVM gate's decision function, batch of 100 scenes.
#   gate_kernel_bench   vectorised float RbfExpansion vs the double Eigen
#                       expression it replaced, side by side
add_executable(gate_kernel_bench ${CMAKE_CURRENT_LIST_DIR}/gate_kernel_bench.cc)
target_link_libraries(gate_kernel_bench PRIVATE grace_ml_gate benchmark::benchmark)
