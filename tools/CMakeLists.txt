# The `grace` command. Each subcommand group lives in its own cmd_*.cc and
# registers itself (see command.h), so groups are added without touching main.
file(GLOB grace_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/grace/cmd_*.cc)
add_library(grace_cli_support STATIC grace/progress.cc grace/command.cc)
target_link_libraries(grace_cli_support PUBLIC CLI11::CLI11 grace_core)
# The client library (grace batch / assess / up / bench) lives in grace/client.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/grace/client/CMakeLists.txt)
  # Its own binary dir: build/tools/grace is the `grace` executable itself.
  add_subdirectory(grace/client ${CMAKE_CURRENT_BINARY_DIR}/grace_client)
endif()
add_executable(grace grace/main.cc ${grace_cmd_sources})
# Libraries the command groups use; a group's library is linked once it exists.
target_link_libraries(grace PRIVATE grace_cli_support nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
foreach(lib grace_security grace_data grace_ml grace_nn grace_llm grace_rpc grace_proto grace_clients grace_gate_service grace_autoencoder_service grace_orchestrator_service grace_llm_service)
  if(TARGET ${lib})
    target_link_libraries(grace PRIVATE ${lib})
  endif()
endforeach()
