set(eval_test_dir ${CMAKE_CURRENT_SOURCE_DIR})
grace_add_test(eval_test
  SOURCES kmeans_test.cc classification_metrics_test.cc regression_metrics_test.cc gate_search_test.cc
          nested_cv_test.cc llm_eval_test.cc
  LIBS grace_eval grace_data)
grace_add_test(score_cv_test SOURCES score_cv_test.cc LIBS grace_eval grace_data)
grace_add_test(prediction_spread_test SOURCES prediction_spread_test.cc LIBS grace_eval grace_data)

# scikit-learn parity of LR and SVM on the same folds (about 40 s of CPU:
# grace eval gate --models lr,svm, then the sklearn nested CV twice). It needs
# the real MANNERS-DB: without it the script reports a skip (exit 77).
# The Debian python (the one with sklearn), not whichever python3 is first on PATH.
set(GRACE_DEBIAN_PYTHON /usr/bin/python3)
add_test(NAME ml_gate_sklearn_parity
         COMMAND ${GRACE_DEBIAN_PYTHON} ${eval_test_dir}/sklearn_parity.py
                 --grace $<TARGET_FILE:grace>
                 --data ${GRACE_MANNERSDB_DIR}/not_normallized.csv
                 --work ${CMAKE_CURRENT_BINARY_DIR}/parity)
set_tests_properties(ml_gate_sklearn_parity PROPERTIES TIMEOUT 600 LABELS "parity" SKIP_RETURN_CODE 77)

# `grace reproduce --quick` (tools/grace/cmd_reproduce.cc, common/eval/reproduce.cc):
# every figure file is written and every number of the paper's tables appears
# in the report (read from the paper's LaTeX). Needs the real MANNERS-DB and
# python3-matplotlib; skips (77) without the data.
add_test(NAME eval_reproduce_quick
         COMMAND ${GRACE_DEBIAN_PYTHON} ${eval_test_dir}/reproduce_quick_test.py
                 --grace $<TARGET_FILE:grace>
                 --paper ${PROJECT_SOURCE_DIR}/../shared/paper/000_0cc6a24e3a0ff059.txt
                 --mannersdb ${GRACE_MANNERSDB_DIR}
                 --work ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(eval_reproduce_quick PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
# grace eval interactive's library on a small generated twin (trains a small GRACE model).
grace_add_test(interactive_eval_test SOURCES interactive_eval_test.cc LIBS grace_eval grace_data)
