# grace_security: credentials without gRPC — SHA-256 token digests and
# constant-time comparison, the client table (--auth-tokens), the method ->
# permission table, the redaction of GetModelInfo details, and a private CA
# for `grace certs` (OpenSSL's libcrypto).
add_library(grace_security STATIC digest.cc permissions.cc client_table.cc certificates.cc stack_credentials.cc
  redaction.cc)
target_link_libraries(grace_security PUBLIC grace_core PRIVATE OpenSSL::Crypto)
