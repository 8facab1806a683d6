grace_add_test(orchestrator_service_test SOURCES orchestrator_service_test.cc
               LIBS grace_orchestrator_service grace_autoencoder_service CURL::libcurl)
grace_add_test(orchestrator_ask_rate_test SOURCES ask_rate_test.cc LIBS grace_orchestrator_service)
