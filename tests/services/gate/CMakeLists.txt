# The tiny gate artifacts are trained in the test (common/eval).
grace_add_test(gate_service_test SOURCES gate_service_test.cc LIBS grace_gate_service grace_eval CURL::libcurl)
add_dependencies(gate_service_test grace-gate)
