# The `grace` command. Each subcommand group lives in its own cmd_*.cc and
# registers itself (see command.h), so groups are added without touching main.
file(GLOB grace_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/grace/cmd_*.cc)
add_library(grace_cli_support STATIC grace/progress.cc grace/command.cc)
target_link_libraries(grace_cli_support PUBLIC CLI11::CLI11 grace_core)
# The client library (grace batch / assess / up / bench); its own binary dir,
# as build/tools/grace is the `grace` executable itself.
add_subdirectory(grace/client ${CMAKE_CURRENT_BINARY_DIR}/grace_client)
add_executable(grace grace/main.cc ${grace_cmd_sources})
# What the command groups include: datasets and research (data, train, eval),
# the served models (explain), the LLM library (llm), credentials (certs),
# the clients. No service library: the commands talk to services over gRPC.
target_link_libraries(grace PRIVATE grace_cli_support grace_clients grace_data grace_data_llm_results grace_eval
                      grace_ml_gate grace_ml_nn grace_llm grace_rpc grace_security grace_api_convert grace_proto
                      nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
# `grace reproduce` draws its figures with this script (matplotlib, /usr/bin/python3).
set_source_files_properties(grace/cmd_reproduce.cc PROPERTIES COMPILE_DEFINITIONS
                            "GRACE_REPRODUCE_PLOTS=\"${CMAKE_CURRENT_SOURCE_DIR}/grace/reproduce_plots.py\"")
