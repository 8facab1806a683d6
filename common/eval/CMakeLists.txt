# grace_eval: the research code -- weak labels (k-means++), classification
# and regression metrics, the gate's randomized search and nested CV, the
# Table I-III runners, and training the gate and autoencoder artifacts from
# a dataset. Linked by tools/, bench/ and tests only: never by a service
# (tests/build/link_set_test.py).
add_library(grace_eval STATIC
  approaches.cc
  calibration_eval.cc
  classification_metrics.cc
  corrector_training.cc
  gate_search.cc
  gate_training.cc
  interactive_eval.cc
  kmeans.cc
  llm_eval.cc
  llm_scores.cc
  nested_cv.cc
  prediction_spread.cc
  regression_metrics.cc
  reproduce.cc
  reproduce_derived.cc
  reproduce_figures.cc
  reproduce_report.cc
  score_cv.cc
  score_training.cc
  weak_labels.cc)
# The score models' training loops at -O3, as when they lived in the network
# library (no value changes: no fast-math, no reassociation).
set_source_files_properties(approaches.cc corrector_training.cc llm_eval.cc llm_scores.cc regression_metrics.cc
                            score_cv.cc score_training.cc PROPERTIES COMPILE_OPTIONS "-O3")
target_link_libraries(grace_eval
  PUBLIC grace_core grace_data grace_data_llm_results grace_ml_gate grace_ml_nn grace_memory Eigen3::Eigen
         nlohmann_json::nlohmann_json Threads::Threads)
