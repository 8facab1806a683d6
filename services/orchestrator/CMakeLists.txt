# grace-orchestrator: the robots' API. grace_orchestrator_service holds the
# routing and the gRPC adapter, so tests run it in-process.
add_library(grace_orchestrator_service STATIC
  backends.cc backend_call.cc call_scope.cc assess_item.cc group_assessment.cc assessor.cc assess_stream.cc explain.cc
  stack_model_info.cc orchestrator_service.cc interaction.cc interaction_flags.cc ask_rate.cc)
target_link_libraries(grace_orchestrator_service PUBLIC grace_api_convert grace_rpc grace_proto grace_memory CLI11::CLI11
  grace_store nlohmann_json::nlohmann_json)
add_executable(grace-orchestrator main.cc)
target_link_libraries(grace-orchestrator PRIVATE grace_orchestrator_service)
