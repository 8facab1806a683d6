grace_add_test(security_test SOURCES security_test.cc LIBS grace_security OpenSSL::Crypto)
grace_add_test(security_redaction_test SOURCES redaction_test.cc LIBS grace_security)
