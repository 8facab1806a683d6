# grace_ml_gate: the uncertainty gate's classifier families behind one
# interface (fit, predict, save, load), the feature standardiser and
# oversampling, and the gate artifact the gate service loads.
add_library(grace_ml_gate STATIC
  calibration.cc
  gate_artifact.cc
  gate_knn.cc
  gate_lr.cc
  gate_mlp.cc
  gate_model.cc
  gate_svm.cc
  gate_xgboost.cc
  rbf_kernel.cc)
# The RBF kernel's loops are written to be vectorised; -O3 lets GCC do it
# (RelWithDebInfo is -O2); -fno-trapping-math lets it if-convert the clamp in
# the exponential. Neither changes a computed value (no reassociation).
set_source_files_properties(rbf_kernel.cc PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
target_include_directories(grace_ml_gate SYSTEM PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(grace_ml_gate
  PUBLIC grace_core Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ${LIBLINEAR_LIBRARY} ${LIBSVM_LIBRARY} xgboost::xgboost spdlog::spdlog fmt::fmt)
