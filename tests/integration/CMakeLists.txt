# Integration tests: real service processes on ephemeral loopback ports,
# started with --port-file through the launcher in tools/grace/client. Tests
# skip (saying which) when a service binary is not built.
add_library(grace_itest_support STATIC test_support.cc)
target_link_libraries(grace_itest_support PUBLIC grace_clients grace_api_convert grace_proto GTest::gtest)
target_compile_definitions(grace_itest_support PRIVATE GRACE_BINARY_DIR="${PROJECT_BINARY_DIR}")

grace_add_test(integration_routes_test SOURCES routes_test.cc LIBS grace_itest_support)
grace_add_test(integration_resilience_test SOURCES resilience_test.cc LIBS grace_itest_support)
grace_add_test(integration_limits_test SOURCES limits_test.cc LIBS grace_itest_support)
# Questions and the preference memory (SQLite, and Redis when redis-server is installed).
grace_add_test(integration_interactive_test SOURCES interactive_test.cc LIBS grace_itest_support grace_store)
# Real MANNERS-DB (8 actions) through the stack `grace up --data real` builds.
grace_add_test(integration_mannersdb_routes_test SOURCES mannersdb_routes_test.cc LIBS grace_itest_support)

# Soak: a paced mix of every call form, bad input, cancelled streams and a
# reload for GRACE_SOAK_SECONDS (60 in ctest); memory, fds and threads
# checked at the end (README "Proof of robustness").
grace_add_test(integration_soak_test SOURCES soak_test.cc LIBS grace_itest_support)

# The Python messages for the third-party client test (protoc --python_out;
# the stubs are written by hand with grpc.Channel.unary_unary).
set(py_out ${CMAKE_CURRENT_BINARY_DIR}/python)
set(py_files)
foreach(p types gate llm autoencoder orchestrator)
  list(APPEND py_files ${py_out}/grace/v1/${p}_pb2.py)
endforeach()
add_custom_command(
  OUTPUT ${py_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${py_out}
  COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${py_out}
    grace/v1/types.proto grace/v1/gate.proto grace/v1/llm.proto grace/v1/autoencoder.proto grace/v1/orchestrator.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/grace/v1/types.proto ${PROJECT_SOURCE_DIR}/proto/grace/v1/orchestrator.proto
    ${PROJECT_SOURCE_DIR}/proto/grace/v1/gate.proto ${PROJECT_SOURCE_DIR}/proto/grace/v1/llm.proto
    ${PROJECT_SOURCE_DIR}/proto/grace/v1/autoencoder.proto
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/proto
  COMMENT "protoc --python_out grace.v1")
add_custom_target(grace_python_protos ALL DEPENDS ${py_files})
add_dependencies(integration_routes_test grace_python_protos)

# The tests start these processes: build them with the tests.
foreach(t integration_routes_test integration_resilience_test integration_mannersdb_routes_test integration_soak_test
    integration_limits_test integration_interactive_test)
  add_dependencies(${t} grace grace-gate grace-autoencoder grace-llm grace-orchestrator)
endforeach()

# The secure stack (`grace up --tls`) from a third-party grpcio client:
# tokens, permissions, mTLS, certificate rotation, no token in logs/metrics.
add_test(NAME integration_security_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/security_test.py)
set_tests_properties(integration_security_test PROPERTIES ENVIRONMENT "GRACE_BINARY_DIR=${PROJECT_BINARY_DIR}"
                     SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS integration)

# Deadlines, client cancels and x-request-id through the four services, with
# grace-llm on the OpenAI-compatible test server.
grace_add_test(integration_cancellation_test SOURCES cancellation_test.cc LIBS grace_itest_support grace_fake_openai)
add_dependencies(integration_cancellation_test grace grace-gate grace-autoencoder grace-llm grace-orchestrator)
# Twice the measured capacity against --max-inflight (grace bench assess --mode overload).
grace_add_test(integration_overload_test SOURCES overload_test.cc LIBS grace_itest_support)
add_dependencies(integration_overload_test grace grace-gate grace-autoencoder grace-llm grace-orchestrator)
