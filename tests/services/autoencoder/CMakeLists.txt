if(TARGET grace_autoencoder_service)
  grace_add_test(autoencoder_service_test SOURCES autoencoder_service_test.cc LIBS grace_autoencoder_service CURL::libcurl)
  add_dependencies(autoencoder_service_test grace-autoencoder)
endif()
