grace_add_test(llm_prompt_test SOURCES prompt_test.cc LIBS grace_llm grace_data)
grace_add_test(llm_openai_backend_test SOURCES openai_backend_test.cc LIBS grace_llm grace_fake_openai grace_data)
grace_add_test(llm_cache_test SOURCES cache_test.cc LIBS grace_llm SQLite::SQLite3)
grace_add_test(llm_labeller_test SOURCES labeller_test.cc LIBS grace_llm grace_data)
grace_add_test(llm_prompt_key_memo_test SOURCES prompt_key_memo_test.cc LIBS grace_llm grace_data)
grace_add_test(llm_worker_pool_test SOURCES worker_pool_test.cc LIBS grace_llm)
# Runs redis-server (skips when it is not installed).
grace_add_test(llm_redis_cache_test SOURCES redis_cache_test.cc LIBS grace_llm)
grace_add_test(llm_rate_limiter_test SOURCES rate_limiter_test.cc LIBS grace_llm)
# Cache keys across processes: the test runs llm_cache_key_main twice.
add_executable(llm_cache_key_main cache_key_main.cc)
target_link_libraries(llm_cache_key_main PRIVATE grace_llm)
grace_add_test(llm_cache_key_test SOURCES cache_key_test.cc LIBS grace_llm)
add_dependencies(llm_cache_key_test llm_cache_key_main)
