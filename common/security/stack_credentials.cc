#include "common/security/stack_credentials.h"

#include <sys/stat.h>

#include <filesystem>
#include <fstream>

#include "common/security/certificates.h"
#include "common/security/client_table.h"
#include "common/security/digest.h"

namespace grace::security {
namespace fs = std::filesystem;
namespace {

Status WriteFile(const std::string& path, const std::string& text, bool secret) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Unavailable("cannot write " + tmp);
    out << text;
    if (!out) return Unavailable("cannot write " + tmp);
  }
  if (secret && chmod(tmp.c_str(), 0600) != 0) return Unavailable("cannot make " + tmp + " private (chmod 600)");
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Unavailable("cannot write " + path + ": " + ec.message());
  return Status::Ok();
}

Status WritePair(const PemPair& pem, const std::string& cert, const std::string& key) {
  GRACE_RETURN_IF_ERROR(WriteFile(key, pem.private_key, true));
  return WriteFile(cert, pem.certificate, false);
}

std::vector<std::string> AllFiles(const StackCredentialPaths& p, bool tokens) {
  std::vector<std::string> files = {p.ca, p.dir + "/ca.key", p.client_cert, p.client_key};
  for (const char* s : kStackServices) {
    files.push_back(p.Cert(s));
    files.push_back(p.Key(s));
  }
  if (tokens) files.insert(files.end(), {p.tokens, p.client_token, p.admin_token});
  return files;
}

}  // namespace

StackCredentialPaths StackPaths(const std::string& dir) {
  StackCredentialPaths p;
  p.dir = dir;
  p.ca = dir + "/ca.crt";
  p.client_cert = dir + "/client.crt";
  p.client_key = dir + "/client.key";
  p.client_token = dir + "/client.token";
  p.admin_token = dir + "/admin.token";
  p.tokens = dir + "/tokens.txt";
  return p;
}

StatusOr<StackCredentialPaths> WriteStackCredentials(const StackCredentialOptions& o) {
  if (o.dir.empty()) return InvalidArgument("--out is empty");
  const StackCredentialPaths paths = StackPaths(o.dir);
  std::error_code ec;
  if (!o.overwrite && fs::exists(paths.ca, ec)) {
    for (const std::string& f : AllFiles(paths, o.tokens)) {
      if (!fs::exists(f, ec)) {
        return FailedPrecondition(o.dir + " has a CA but no " + fs::path(f).filename().string() +
                                  "; use a new directory, or --force to make a new CA and everything it signs");
      }
    }
    return paths;  // reuse
  }
  fs::create_directories(o.dir, ec);
  if (ec) return Unavailable("cannot create " + o.dir + ": " + ec.message());
  GRACE_ASSIGN_OR_RETURN(CertificateAuthority ca, CertificateAuthority::Create("GRACE stack CA", o.days));
  for (const char* service : kStackServices) {
    const std::string s(service);
    CertificateRequest request{.common_name = "grace-" + s,
                               .dns_names = {"localhost", s, "grace-" + s, "grace-" + s + "." + o.kubernetes_namespace + ".svc",
                                             "grace-" + s + "." + o.kubernetes_namespace + ".svc.cluster.local"},
                               .ip_addresses = {"127.0.0.1", "::1"},
                               .server = true,
                               .client = s == "orchestrator",
                               .days = o.days};
    request.dns_names.insert(request.dns_names.end(), o.extra_dns.begin(), o.extra_dns.end());
    request.ip_addresses.insert(request.ip_addresses.end(), o.extra_ips.begin(), o.extra_ips.end());
    GRACE_ASSIGN_OR_RETURN(const PemPair pem, ca.Issue(request));
    GRACE_RETURN_IF_ERROR(WritePair(pem, paths.Cert(s), paths.Key(s)));
  }
  GRACE_ASSIGN_OR_RETURN(const PemPair client, ca.Issue({.common_name = "grace-client",
                                                         .dns_names = {"grace-client"},
                                                         .client = true,
                                                         .days = o.days}));
  GRACE_RETURN_IF_ERROR(WritePair(client, paths.client_cert, paths.client_key));
  if (o.tokens) {
    GRACE_ASSIGN_OR_RETURN(const std::string client_token, RandomToken());
    GRACE_ASSIGN_OR_RETURN(const std::string admin_token, RandomToken());
    GRACE_RETURN_IF_ERROR(WriteFile(paths.client_token, client_token + "\n", true));
    GRACE_RETURN_IF_ERROR(WriteFile(paths.admin_token, admin_token + "\n", true));
    const std::string table =
        "# GRACE clients: client-id  sha256:<SHA-256 of the token>|san:<certificate name>  permissions\n" +
        TokenLine("client", client_token, *PermissionSet::Parse("assess,explain")) +
        TokenLine("admin", admin_token, *PermissionSet::Parse("assess,explain,admin")) +
        SanLine("orchestrator", kOrchestratorIdentity, *PermissionSet::Parse("internal"));
    GRACE_RETURN_IF_ERROR(WriteFile(paths.tokens, table, false));
  }
  // The CA certificate last: a directory with ca.crt is complete.
  GRACE_RETURN_IF_ERROR(WriteFile(o.dir + "/ca.key", ca.pem().private_key, true));
  GRACE_RETURN_IF_ERROR(WriteFile(paths.ca, ca.pem().certificate, false));
  return paths;
}

}  // namespace grace::security
