// The credentials of one GRACE stack in a directory: what `grace certs` and
// `grace up --tls` write, and what the compose and Kubernetes examples mount.
//
//   ca.crt ca.key                      the private CA (keep ca.key offline)
//   <service>.crt <service>.key        server certificates for orchestrator,
//                                      gate, llm, autoencoder; the
//                                      orchestrator's also serves as its client
//                                      certificate towards the backends
//   client.crt client.key              a client certificate (robots, CLI)
//   tokens.txt                         the --auth-tokens table (with tokens)
//   client.token admin.token           bearer tokens (with tokens)
//
// Server certificates name localhost, 127.0.0.1, ::1, the compose service
// name (gate), grace-<service> and its Kubernetes forms
// (grace-<service>.grace.svc[.cluster.local]). Private keys are mode 0600.
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"

namespace grace::security {

inline constexpr const char* kStackServices[] = {"orchestrator", "gate", "llm", "autoencoder"};

struct StackCredentialOptions {
  std::string dir;
  int days = 365;
  std::vector<std::string> extra_dns{};  // added to every server certificate
  std::vector<std::string> extra_ips{};
  bool tokens = false;                   // also tokens.txt, client.token, admin.token
  bool overwrite = false;                // replace an existing CA and everything it signed
  std::string kubernetes_namespace = "grace";
};

struct StackCredentialPaths {
  std::string dir, ca, client_cert, client_key, client_token, admin_token, tokens;
  std::string Cert(const std::string& service) const { return dir + "/" + service + ".crt"; }
  std::string Key(const std::string& service) const { return dir + "/" + service + ".key"; }
};

StackCredentialPaths StackPaths(const std::string& dir);

// Writes the set. An existing ca.crt is reused as it is (nothing rewritten)
// unless overwrite; FAILED_PRECONDITION when it is there but incomplete.
StatusOr<StackCredentialPaths> WriteStackCredentials(const StackCredentialOptions& options);

// The client identity the backends' token tables know the orchestrator by.
inline constexpr char kOrchestratorIdentity[] = "grace-orchestrator";

}  // namespace grace::security
