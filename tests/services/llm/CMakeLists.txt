# The OpenAI-compatible test server (library + a small executable for manual
# runs) and the grace-llm service tests.
add_library(grace_fake_openai STATIC fake_openai_server.cc)
target_include_directories(grace_fake_openai PUBLIC ${HTTPLIB_INCLUDE_DIR})
# Debian builds cpp-httplib as a shared library (the header only declares).
find_library(HTTPLIB_LIBRARY cpp-httplib REQUIRED)
target_link_libraries(grace_fake_openai PUBLIC ${HTTPLIB_LIBRARY})
target_link_libraries(grace_fake_openai PUBLIC nlohmann_json::nlohmann_json Threads::Threads)
add_executable(grace-fake-openai fake_openai_main.cc)
target_link_libraries(grace-fake-openai PRIVATE grace_fake_openai)

grace_add_test(llm_service_test SOURCES llm_service_test.cc
               LIBS grace_llm_service grace_fake_openai grace_data)
grace_add_test(llm_process_test SOURCES llm_process_test.cc
               LIBS grace_api_convert grace_clients grace_data grace_fake_openai grace_proto ${HIREDIS_LIBRARY})
target_include_directories(llm_process_test PRIVATE ${HIREDIS_INCLUDE_DIR})
add_dependencies(llm_process_test grace-llm)
