# The model libraries the services serve, one per folder:
#   gate/  grace_ml_gate  the gate's classifier families (liblinear, libsvm,
#                         xgboost, own KNN / MLP): fit, predict, the artifact
#   nn/    grace_ml_nn    Eigen networks, Adam, the training loop, the GRACE
#                         model and its artifact
# Neither links common/data: training from a dataset is common/eval.
add_subdirectory(gate)
add_subdirectory(nn)
