# grace_llm: prompts, backends (OpenAI-compatible HTTP, replay, sim), the
# top-k answer cache (L1 LRU, L2 SQLite / Redis, single flight) and the
# explanation labeller. No gRPC in its headers.
file(GLOB grace_llm_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(grace_llm STATIC ${grace_llm_sources})
target_link_libraries(grace_llm PUBLIC grace_core grace_data_sim_llm grace_data_llm_results
  PRIVATE grace_store CURL::libcurl
  PUBLIC spdlog::spdlog fmt::fmt prometheus-cpp::core nlohmann_json::nlohmann_json)
