# llm: the top-k cache tiers and cached Score calls through the gRPC service.
#   llm_cache_bench   L1 hit, prompt + key + L1, 100 concurrent identical misses
#   llm_score_bench   cached Score actions/s (gRPC loopback and in-process)
foreach(name llm_cache_bench llm_score_bench)
  add_executable(${name} ${CMAKE_CURRENT_LIST_DIR}/${name}.cc)
  target_link_libraries(${name} PRIVATE grace_llm_service grace_data benchmark::benchmark)
endforeach()
