# grace_clients: what the `grace` client commands are made of (scene files,
# the batch runner, the load generator, the process launcher, the
# four-service stack and the flags these commands share). The integration
# tests use the launcher too.
add_library(grace_clients STATIC scene_file.cc records.cc batch_runner.cc load_generator.cc overload.cc process.cc stack.cc
  artifacts.cc cli_flags.cc scene_flags.cc stack_flags.cc cpu_affinity.cc)
target_link_libraries(grace_clients PUBLIC grace_api_convert grace_rpc grace_proto grace_data grace_cli_support
  nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
target_compile_definitions(grace_clients PRIVATE GRACE_DEFAULT_MANNERSDB_DIR="${GRACE_MANNERSDB_DIR}")
