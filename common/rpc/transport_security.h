// TLS, mutual TLS and per-client credentials for every server and channel.
//
// Servers: --tls-cert/--tls-key serve TLS; --tls-client-ca also requires and
// verifies client certificates (mTLS); --auth-tokens FILE (common/security/
// client_table.h) identifies each caller by a bearer token or, under mTLS,
// by its certificate name, and checks the method's permission
// (common/security/permissions.h) before the handler runs: UNAUTHENTICATED
// for missing or unknown credentials, PERMISSION_DENIED for a known client
// calling a method it may not call. Certificate files and the token file
// are re-read when they change (rotation without a restart).
//
// Channels: --tls-ca verifies the server; --tls-client-cert/--tls-client-key
// present a client certificate; --token-file sends `authorization: Bearer`.
#pragma once

#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include "common/core/status.h"
#include "common/rpc/metrics.h"
#include "common/security/permissions.h"

namespace grace::rpc {

struct ServerSecurityOptions {
  std::string tls_cert{};       // PEM certificate chain
  std::string tls_key{};        // PEM private key
  std::string tls_client_ca{};  // PEM CA bundle; set = mTLS
  std::string auth_tokens{};    // client table; set = authentication + permissions
  int tls_refresh_s = 10;     // how often certificate and token files are checked for changes
  bool reflection = true;
  bool tls() const { return !tls_cert.empty(); }
};

// --tls-cert, --tls-key, --tls-client-ca, --auth-tokens, --tls-refresh-s,
// --reflection, each with its GRACE_* variable.
void AddServerSecurityFlags(CLI::App& app, ServerSecurityOptions& options);
// Flag combinations and the files themselves (readable PEM, key matching
// the certificate, a parsable token table), so a bad deployment fails at
// start with the flag's name rather than at the first handshake.
Status CheckServerSecurity(const ServerSecurityOptions& options);
// metrics may be null; denied calls are counted in grace_rpc_requests_total
// with their code.
StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(const ServerSecurityOptions& options,
                                                                         Metrics* metrics);

struct ChannelSecurityOptions {
  std::string tls_ca{};           // PEM CA bundle that signed the server; set = TLS
  std::string tls_client_cert{};  // mTLS client certificate
  std::string tls_client_key{};
  std::string token_file{};       // file holding a bearer token
  std::string tls_server_name{};  // expected server name when it differs from the address
  int tls_refresh_s = 10;
  bool tls() const { return !tls_ca.empty(); }
};

// --tls-ca, --tls-client-cert, --tls-client-key, --token-file,
// --tls-server-name, with GRACE_* variables.
void AddChannelSecurityFlags(CLI::App& app, ChannelSecurityOptions& options);
Status CheckChannelSecurity(const ChannelSecurityOptions& options);
// Insecure credentials when no TLS option is set.
StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeChannelCredentials(const ChannelSecurityOptions& options);
// The channel arguments TLS needs (server name override).
void AddChannelSecurityArgs(const ChannelSecurityOptions& options, grpc::ChannelArguments* args);

// Who called, as the server's credentials established it.
struct Caller {
  bool authenticated = false;  // false: the server runs without --auth-tokens
  std::string client_id{};       // from the token table, else the certificate name, else ""
  security::PermissionSet permissions = security::PermissionSet::All();
  bool Has(security::Permission p) const { return permissions.Has(p); }
};
Caller CallerOf(const grpc::ServerContextBase& context);

}  // namespace grace::rpc
