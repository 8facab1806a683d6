# The artifact tests train their artifacts with common/eval; the family
# tests score with its classification metrics.
grace_add_test(ml_gate_test SOURCES gate_model_test.cc gate_artifact_test.cc calibration_test.cc LIBS grace_ml_gate grace_eval)
grace_add_test(ml_rbf_kernel_test SOURCES rbf_kernel_test.cc LIBS grace_ml_gate)
