# grace_ml: weak labels (k-means++), classification metrics, the gate's
# classifier families (liblinear, libsvm, xgboost, own KNN / MLP), nested
# cross-validation with randomized search, and the gate artifact.
set(grace_ml_dir ${CMAKE_CURRENT_LIST_DIR})
add_library(grace_ml STATIC
  ${grace_ml_dir}/kmeans.cc
  ${grace_ml_dir}/weak_labels.cc
  ${grace_ml_dir}/classification_metrics.cc
  ${grace_ml_dir}/gate_model.cc
  ${grace_ml_dir}/gate_lr.cc
  ${grace_ml_dir}/gate_svm.cc
  ${grace_ml_dir}/rbf_kernel.cc
  ${grace_ml_dir}/gate_xgboost.cc
  ${grace_ml_dir}/gate_knn.cc
  ${grace_ml_dir}/gate_mlp.cc
)
foreach(src gate_search.cc nested_cv.cc gate_artifact.cc)
  if(EXISTS ${grace_ml_dir}/${src})
    target_sources(grace_ml PRIVATE ${grace_ml_dir}/${src})
  endif()
endforeach()
# The RBF kernel's loops are written to be vectorised; -O3 lets GCC do it
# (RelWithDebInfo is -O2); -fno-trapping-math lets it if-convert the clamp in
# the exponential. Neither changes a computed value (no reassociation).
set_source_files_properties(${grace_ml_dir}/rbf_kernel.cc PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
target_include_directories(grace_ml SYSTEM PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(grace_ml
  PUBLIC grace_core Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ${LIBLINEAR_LIBRARY} ${LIBSVM_LIBRARY} xgboost::xgboost spdlog::spdlog fmt::fmt)
if(TARGET grace_data)
  target_link_libraries(grace_ml PUBLIC grace_data)
endif()
