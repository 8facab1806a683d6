if(TARGET grace_orchestrator_service AND TARGET grace_autoencoder_service)
  grace_add_test(orchestrator_service_test SOURCES orchestrator_service_test.cc
                 LIBS grace_orchestrator_service grace_autoencoder_service CURL::libcurl)
endif()
