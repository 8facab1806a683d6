// `grace certs`: a private CA and the certificates (and, with --tokens, the
// bearer tokens) of one stack, for `grace up --tls`, compose and first
// deployments. Made with OpenSSL's library, not by shelling out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "common/security/stack_credentials.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

int RunCerts(const security::StackCredentialOptions& o) {
  auto paths = security::WriteStackCredentials(o);
  if (!paths.ok()) {
    std::cerr << "grace certs: " << paths.status().ToString() << "\n";
    return 2;
  }
  std::cout << "CA:           " << paths->ca << " (ca.key signs new certificates: keep it offline)\n";
  for (const char* s : security::kStackServices) {
    std::cout << "server:       " << paths->Cert(s) << "  " << paths->Key(s) << "\n";
  }
  std::cout << "client:       " << paths->client_cert << "  " << paths->client_key << "\n";
  if (o.tokens) {
    std::cout << "token table:  " << paths->tokens << " (--auth-tokens of the orchestrator and the backends)\n"
              << "tokens:       " << paths->client_token << " (assess, explain)  " << paths->admin_token
              << " (assess, explain, admin)\n";
  }
  return 0;
}

void Register(CLI::App& root) {
  auto o = std::make_shared<security::StackCredentialOptions>();
  CLI::App* cmd = root.add_subcommand(
      "certs", "Make a private CA and the server and client certificates of a stack (an existing set is kept)");
  cmd->add_option("--out", o->dir, "Directory to write to")->required();
  cmd->add_option("--days", o->days, "Validity in days")->check(CLI::Range(1, 3650))->capture_default_str();
  cmd->add_option("--dns", o->extra_dns, "Extra DNS name for every server certificate (repeatable)");
  cmd->add_option("--ip", o->extra_ips, "Extra IP address for every server certificate (repeatable)");
  cmd->add_option("--namespace", o->kubernetes_namespace, "Kubernetes namespace in the service names")
      ->capture_default_str();
  cmd->add_flag("--tokens", o->tokens, "Also write bearer tokens and the token table (tokens.txt)");
  cmd->add_flag("--force", o->overwrite, "Make a new CA even if DIR has one (everything it signed is replaced)");
  cmd->callback([o] { ExitCode() = RunCerts(*o); });
}

CommandGroup kGroup("certs", Register);

}  // namespace
}  // namespace grace::cli
