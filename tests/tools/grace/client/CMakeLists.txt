grace_add_test(batch_runner_test SOURCES batch_runner_test.cc LIBS grace_clients)
# The SIGKILL test runs the real `grace batch`.
add_dependencies(batch_runner_test grace)
grace_add_test(cpu_affinity_test SOURCES cpu_affinity_test.cc LIBS grace_clients)
