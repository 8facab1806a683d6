set(gate_test_dir ${CMAKE_CURRENT_LIST_DIR})
grace_add_test(ml_gate_test
  SOURCES ${gate_test_dir}/kmeans_test.cc ${gate_test_dir}/classification_metrics_test.cc
          ${gate_test_dir}/gate_model_test.cc ${gate_test_dir}/nested_cv_test.cc
          ${gate_test_dir}/gate_artifact_test.cc
  LIBS grace_ml grace_data)

# scikit-learn parity of LR and SVM on the same folds (about 40 s of CPU:
# grace eval gate --models lr,svm, then the sklearn nested CV twice).
# The Debian python (the one with sklearn), not whichever python3 is first on PATH.
set(GRACE_DEBIAN_PYTHON /usr/bin/python3)
if(EXISTS ${GRACE_DEBIAN_PYTHON} AND EXISTS ${GRACE_MANNERSDB_DIR}/not_normallized.csv AND TARGET grace)
  add_test(NAME ml_gate_sklearn_parity
           COMMAND ${GRACE_DEBIAN_PYTHON} ${gate_test_dir}/sklearn_parity.py
                   --grace $<TARGET_FILE:grace>
                   --data ${GRACE_MANNERSDB_DIR}/not_normallized.csv
                   --work ${CMAKE_CURRENT_BINARY_DIR}/parity)
  set_tests_properties(ml_gate_sklearn_parity PROPERTIES TIMEOUT 600 LABELS "parity")
endif()

grace_add_test(ml_rbf_kernel_test SOURCES ${gate_test_dir}/rbf_kernel_test.cc LIBS grace_ml)
