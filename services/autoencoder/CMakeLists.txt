# grace-autoencoder: the autoencoder service. grace_autoencoder_service holds
# the gRPC adapter and the validation, so tests run it in-process. It serves
# the GRACE model of common/ml/nn and links no dataset, research or gate
# library (no libsvm, liblinear, xgboost).
add_library(grace_autoencoder_service STATIC autoencoder_service.cc)
target_link_libraries(grace_autoencoder_service PUBLIC grace_ml_nn grace_api_convert grace_rpc grace_proto)
add_executable(grace-autoencoder main.cc)
target_link_libraries(grace-autoencoder PRIVATE grace_autoencoder_service)
