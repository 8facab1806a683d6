# grace-gate: the uncertainty gate service. grace_gate_service holds the gRPC
# adapter and the validation, so tests run it in-process. It serves the gate
# families of common/ml/gate and links no dataset or research library.
add_library(grace_gate_service STATIC gate_service.cc)
target_link_libraries(grace_gate_service PUBLIC grace_ml_gate grace_api_convert grace_rpc grace_proto)
add_executable(grace-gate main.cc)
target_link_libraries(grace-gate PRIVATE grace_gate_service)
