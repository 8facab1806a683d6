grace_add_test(rpc_test SOURCES server_test.cc channel_test.cc rate_limiter_test.cc LIBS grace_rpc grace_security grace_proto CURL::libcurl)
grace_add_test(rpc_transport_security_test SOURCES transport_security_test.cc LIBS grace_rpc grace_security grace_proto CURL::libcurl)
