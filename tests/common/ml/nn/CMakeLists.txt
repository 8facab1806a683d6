grace_add_test(nn_layers_test SOURCES nn_layers_test.cc LIBS grace_ml_nn)
# The toy GRACE model is scored with common/eval's RMSE.
grace_add_test(grace_model_test SOURCES grace_model_test.cc LIBS grace_ml_nn grace_eval)
grace_add_test(answer_calibration_test SOURCES answer_calibration_test.cc LIBS grace_ml_nn)
