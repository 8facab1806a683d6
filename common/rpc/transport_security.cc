#include "common/rpc/transport_security.h"

#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <mutex>
#include <sstream>

#include <grpcpp/security/auth_metadata_processor.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>
#include <spdlog/spdlog.h>

#include "common/rpc/tsan_handover.h"
#include "common/security/certificates.h"
#include "common/security/client_table.h"

namespace grace::rpc {
namespace {

using security::Access;
using security::ClientTable;
using Clock = std::chrono::steady_clock;

constexpr char kClientIdProperty[] = "grace_client_id";
constexpr char kPermissionsProperty[] = "grace_permissions";
constexpr char kSanProperty[] = "x509_subject_alternative_name";
constexpr char kCommonNameProperty[] = "x509_common_name";
constexpr size_t kMaxPemBytes = 1 << 20;
constexpr size_t kMaxTokenBytes = 4096;

StatusOr<std::string> ReadSmallFile(const std::string& path, size_t limit, const std::string& flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot read " + flag + " " + path);
  std::string text(limit + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(in.gcount()));
  if (text.size() > limit) return InvalidArgument(flag + " " + path + " is larger than " + std::to_string(limit) + " bytes");
  return text;
}

StatusOr<std::string> ReadToken(const std::string& path) {
  GRACE_ASSIGN_OR_RETURN(std::string token, ReadSmallFile(path, kMaxTokenBytes, "--token-file"));
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.empty()) return InvalidArgument("--token-file " + path + " is empty");
  for (unsigned char c : token) {
    // A metadata value must be printable ASCII; the token is not echoed.
    if (c < 0x21 || c > 0x7e) return InvalidArgument("--token-file " + path + " holds a character that is not printable ASCII");
  }
  return token;
}

// The method's short name for metrics; attacker-chosen paths count as
// "unknown" so the label stays bounded.
std::string MetricMethod(std::string_view path, const security::MethodRule& rule) {
  if (rule.access == Access::kDenied) return "unknown";
  const size_t slash = path.rfind('/');
  return std::string(path.substr(slash + 1));
}

// Logs at most one denial per second (a flood of bad tokens must not flood
// the log); the others are counted in metrics only.
class DenialLog {
 public:
  void Warn(const std::string& message) {
    const int64_t now = std::chrono::duration_cast<std::chrono::seconds>(Clock::now().time_since_epoch()).count();
    int64_t last = last_.load(std::memory_order_relaxed);
    if (now == last || !last_.compare_exchange_strong(last, now)) {
      suppressed_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const int64_t suppressed = suppressed_.exchange(0);
    if (suppressed > 0) {
      spdlog::warn("auth: {} (and {} more refused calls since the last message)", message, suppressed);
    } else {
      spdlog::warn("auth: {}", message);
    }
  }

 private:
  std::atomic<int64_t> last_{0};
  std::atomic<int64_t> suppressed_{0};
};

class ClientTableWatcher {
 public:
  ClientTableWatcher(std::string path, std::shared_ptr<const ClientTable> table, int refresh_s)
      : path_(std::move(path)), table_(std::move(table)), refresh_(std::chrono::seconds(refresh_s)) {
    stamp_ = Stamp();
    next_check_ = (Clock::now() + refresh_).time_since_epoch().count();
  }

  std::shared_ptr<const ClientTable> Current() {
    const int64_t now = Clock::now().time_since_epoch().count();
    int64_t due = next_check_.load(std::memory_order_relaxed);
    if (now >= due && next_check_.compare_exchange_strong(due, (Clock::now() + refresh_).time_since_epoch().count())) {
      Refresh();
    }
    std::lock_guard<std::mutex> lock(mu_);
    return table_;
  }

 private:
  std::pair<int64_t, int64_t> Stamp() const {
    struct stat st {};
    if (stat(path_.c_str(), &st) != 0) return {-1, -1};
    return {static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec, static_cast<int64_t>(st.st_size)};
  }

  void Refresh() {
    const auto stamp = Stamp();
    if (stamp == stamp_) return;
    stamp_ = stamp;
    auto table = ClientTable::Load(path_);
    if (!table.ok()) {
      spdlog::error("auth: keeping the previous client table; {}", table.status().ToString());
      return;
    }
    spdlog::info("auth: reloaded --auth-tokens {} ({} clients)", path_, table->size());
    auto fresh = std::make_shared<const ClientTable>(std::move(*table));
    std::lock_guard<std::mutex> lock(mu_);
    table_ = std::move(fresh);
  }

  const std::string path_;
  std::mutex mu_;
  std::shared_ptr<const ClientTable> table_;
  const Clock::duration refresh_;
  std::atomic<int64_t> next_check_;
  std::pair<int64_t, int64_t> stamp_;  // touched only by the thread that won next_check_
};

// Authenticates every call that is not open and checks the method's
// permission, before the call reaches a handler. Runs inline on gRPC's
// thread (IsBlocking false): a table lookup and one SHA-256.
class AuthProcessor final : public grpc::AuthMetadataProcessor {
 public:
  // gRPC calls Process (on its own threads) only once the processor has been
  // handed to it (SetAuthMetadataProcessor, then the server's start): what
  // the constructor set is Process's (TSan, tsan_handover.h).
  AuthProcessor(std::unique_ptr<ClientTableWatcher> table, Metrics* metrics)
      : table_(std::move(table)), metrics_(metrics) {
    tsan::HandOver(this, tsan::Edge::kStart);
  }

  bool IsBlocking() const override { return false; }

  grpc::Status Process(const InputMetadata& metadata, grpc::AuthContext* context, OutputMetadata* consumed,
                       OutputMetadata*) override {
    tsan::TakeOver(this, tsan::Edge::kStart);
    const auto path_entry = metadata.find(":path");
    const std::string_view path =
        path_entry == metadata.end() ? std::string_view() : std::string_view(path_entry->second.data(), path_entry->second.size());
    const security::MethodRule rule = security::RuleFor(path);
    if (rule.access == Access::kOpen) return grpc::Status::OK;

    const std::shared_ptr<const ClientTable> table = table_->Current();
    const security::Client* client = nullptr;
    const auto auth = metadata.find("authorization");
    if (auth != metadata.end()) {
      // Consumed: the handler never sees the token (and cannot log it).
      consumed->insert({"authorization", std::string(auth->second.data(), auth->second.size())});
      const std::string_view value(auth->second.data(), auth->second.size());
      if (!value.starts_with("Bearer ")) {
        return Deny(path, rule, grpc::StatusCode::UNAUTHENTICATED, "authorization metadata is not 'Bearer <token>'");
      }
      client = table->FindByToken(value.substr(7));
      if (client == nullptr) {
        return Deny(path, rule, grpc::StatusCode::UNAUTHENTICATED, "the bearer token is not one of --auth-tokens");
      }
    } else {
      for (const grpc::string_ref& san : context->FindPropertyValues(kSanProperty)) {
        client = table->FindBySan(std::string_view(san.data(), san.size()));
        if (client != nullptr) break;
      }
      if (client == nullptr) {
        return Deny(path, rule, grpc::StatusCode::UNAUTHENTICATED,
                    "no credentials: send 'authorization: Bearer <token>' or a client certificate whose name is "
                    "listed in --auth-tokens");
      }
    }
    if (rule.access == Access::kDenied) {
      return Deny(path, rule, grpc::StatusCode::PERMISSION_DENIED,
                  "client '" + client->id + "' called a method this server does not serve to clients");
    }
    if (rule.access == Access::kPermission && !client->permissions.Intersects(rule.any_of)) {
      return Deny(path, rule, grpc::StatusCode::PERMISSION_DENIED,
                  "client '" + client->id + "' may not call " + std::string(path) + " (needs permission " +
                      rule.any_of.ToString() + "; has " + client->permissions.ToString() + ")");
    }
    // This gRPC (1.51) hands the processor the connection's auth context,
    // not a per-call copy: what is added stays for every later call on the
    // connection. So the identity is recorded once per connection, and a
    // connection carries one client: a call with another client's token on
    // it is refused (fail closed) rather than read as the first client.
    const auto known = context->FindPropertyValues(kClientIdProperty);
    if (!known.empty()) {
      if (std::string_view(known.front().data(), known.front().size()) == client->id) return grpc::Status::OK;
      return Deny(path, rule, grpc::StatusCode::UNAUTHENTICATED,
                  "this connection already carries another client's identity; use one channel per client");
    }
    context->AddProperty(kClientIdProperty, client->id);
    context->AddProperty(kPermissionsProperty, client->permissions.ToString());
    return grpc::Status::OK;
  }

 private:
  grpc::Status Deny(std::string_view path, const security::MethodRule& rule, grpc::StatusCode code,
                    const std::string& message) {
    if (metrics_ != nullptr) metrics_->ObserveRpc(MetricMethod(path, rule), code, 0.0);
    denials_.Warn(std::string(GrpcCodeName(code)) + " " +
                  (rule.access == Access::kDenied ? std::string("(unknown method)") : std::string(path)) + ": " +
                  message);
    return grpc::Status(code, message);
  }

  std::unique_ptr<ClientTableWatcher> table_;
  Metrics* metrics_;
  DenialLog denials_;
};

Status CheckPemFile(const std::string& path, const std::string& flag) {
  GRACE_ASSIGN_OR_RETURN(const std::string pem, ReadSmallFile(path, kMaxPemBytes, flag));
  return security::CheckCertificates(pem, flag + " " + path);
}

Status CheckKeyPairFiles(const std::string& cert, const std::string& key, const std::string& flags) {
  GRACE_ASSIGN_OR_RETURN(const std::string cert_pem, ReadSmallFile(cert, kMaxPemBytes, flags));
  GRACE_ASSIGN_OR_RETURN(const std::string key_pem, ReadSmallFile(key, kMaxPemBytes, flags));
  return security::CheckKeyPair(cert_pem, key_pem, flags + " (" + cert + ", " + key + ")");
}

unsigned int RefreshSeconds(int s) { return static_cast<unsigned int>(s < 1 ? 1 : s); }

}  // namespace

void AddServerSecurityFlags(CLI::App& app, ServerSecurityOptions& o) {
  app.add_option("--tls-cert", o.tls_cert, "PEM certificate (chain) to serve TLS with; re-read when it changes")
      ->envname("GRACE_TLS_CERT");
  app.add_option("--tls-key", o.tls_key, "PEM private key of --tls-cert")->envname("GRACE_TLS_KEY");
  app.add_option("--tls-client-ca", o.tls_client_ca,
                 "PEM CA bundle: require client certificates signed by it (mutual TLS)")
      ->envname("GRACE_TLS_CLIENT_CA");
  app.add_option("--auth-tokens", o.auth_tokens,
                 "Client table: 'client-id sha256:<digest>|san:<name> permissions' per line; every call but health "
                 "checks must then authenticate (needs --tls-cert)")
      ->envname("GRACE_AUTH_TOKENS");
  app.add_option("--tls-refresh-s", o.tls_refresh_s, "How often certificate and token files are checked for changes")
      ->envname("GRACE_TLS_REFRESH_S")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  app.add_option("--reflection", o.reflection,
                 "Serve gRPC server reflection (turn off where clients need not discover the API)")
      ->envname("GRACE_REFLECTION")
      ->capture_default_str();
}

Status CheckServerSecurity(const ServerSecurityOptions& o) {
  if (o.tls_cert.empty() != o.tls_key.empty()) return InvalidArgument("--tls-cert and --tls-key go together");
  if (!o.tls()) {
    if (!o.tls_client_ca.empty()) return InvalidArgument("--tls-client-ca needs --tls-cert and --tls-key");
    if (!o.auth_tokens.empty()) {
      return InvalidArgument("--auth-tokens needs --tls-cert and --tls-key: bearer tokens are not accepted over "
                             "plaintext");
    }
    return Status::Ok();
  }
  GRACE_RETURN_IF_ERROR(CheckKeyPairFiles(o.tls_cert, o.tls_key, "--tls-cert / --tls-key"));
  if (!o.tls_client_ca.empty()) GRACE_RETURN_IF_ERROR(CheckPemFile(o.tls_client_ca, "--tls-client-ca"));
  if (!o.auth_tokens.empty()) {
    auto table = security::ClientTable::Load(o.auth_tokens);
    if (!table.ok()) return table.status().WithContext("--auth-tokens");
  }
  return Status::Ok();
}

StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(const ServerSecurityOptions& o,
                                                                         Metrics* metrics) {
  GRACE_RETURN_IF_ERROR(CheckServerSecurity(o));
  if (!o.tls()) return grpc::InsecureServerCredentials();
  const unsigned int refresh = RefreshSeconds(o.tls_refresh_s);
  auto provider = o.tls_client_ca.empty()
                      ? std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(o.tls_key, o.tls_cert, refresh)
                      : std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(o.tls_key, o.tls_cert,
                                                                                             o.tls_client_ca, refresh);
  grpc::experimental::TlsServerCredentialsOptions options(provider);
  options.watch_identity_key_cert_pairs();
  if (o.tls_client_ca.empty()) {
    options.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  } else {
    options.watch_root_certs();
    options.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  }
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::experimental::TlsServerCredentials(options);
  if (!credentials) return Internal("gRPC refused the TLS server options (--tls-cert/--tls-key/--tls-client-ca)");
  if (!o.auth_tokens.empty()) {
    GRACE_ASSIGN_OR_RETURN(ClientTable table, ClientTable::Load(o.auth_tokens));
    spdlog::info("auth: {} clients from --auth-tokens {}", table.size(), o.auth_tokens);
    auto watcher = std::make_unique<ClientTableWatcher>(o.auth_tokens, std::make_shared<const ClientTable>(std::move(table)),
                                                        o.tls_refresh_s);
    credentials->SetAuthMetadataProcessor(std::make_shared<AuthProcessor>(std::move(watcher), metrics));
  }
  return credentials;
}

void AddChannelSecurityFlags(CLI::App& app, ChannelSecurityOptions& o) {
  app.add_option("--tls-ca", o.tls_ca, "PEM CA bundle to verify the server with (turns TLS on)")->envname("GRACE_TLS_CA");
  app.add_option("--tls-client-cert", o.tls_client_cert, "PEM client certificate for mutual TLS")
      ->envname("GRACE_TLS_CLIENT_CERT");
  app.add_option("--tls-client-key", o.tls_client_key, "PEM private key of --tls-client-cert")
      ->envname("GRACE_TLS_CLIENT_KEY");
  app.add_option("--token-file", o.token_file, "File holding this client's bearer token (needs --tls-ca)")
      ->envname("GRACE_TOKEN_FILE");
  app.add_option("--tls-server-name", o.tls_server_name,
                 "Server name to verify when it differs from the address (e.g. grace-gate for 10.0.0.5:7101)")
      ->envname("GRACE_TLS_SERVER_NAME");
}

Status CheckChannelSecurity(const ChannelSecurityOptions& o) {
  if (o.tls_client_cert.empty() != o.tls_client_key.empty()) {
    return InvalidArgument("--tls-client-cert and --tls-client-key go together");
  }
  if (!o.tls()) {
    if (!o.tls_client_cert.empty()) return InvalidArgument("--tls-client-cert needs --tls-ca");
    if (!o.token_file.empty()) {
      return InvalidArgument("--token-file needs --tls-ca: bearer tokens are not sent over plaintext");
    }
    return Status::Ok();
  }
  GRACE_RETURN_IF_ERROR(CheckPemFile(o.tls_ca, "--tls-ca"));
  if (!o.tls_client_cert.empty()) {
    GRACE_RETURN_IF_ERROR(CheckKeyPairFiles(o.tls_client_cert, o.tls_client_key, "--tls-client-cert / --tls-client-key"));
  }
  if (!o.token_file.empty()) GRACE_RETURN_IF_ERROR(ReadToken(o.token_file).status());
  return Status::Ok();
}

StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeChannelCredentials(const ChannelSecurityOptions& o) {
  GRACE_RETURN_IF_ERROR(CheckChannelSecurity(o));
  if (!o.tls()) return grpc::InsecureChannelCredentials();
  const unsigned int refresh = RefreshSeconds(o.tls_refresh_s);
  auto provider = o.tls_client_cert.empty()
                      ? std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(o.tls_ca, refresh)
                      : std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
                            o.tls_client_key, o.tls_client_cert, o.tls_ca, refresh);
  grpc::experimental::TlsChannelCredentialsOptions options;
  options.set_certificate_provider(provider);
  options.watch_root_certs();
  if (!o.tls_client_cert.empty()) options.watch_identity_key_cert_pairs();
  options.set_verify_server_certs(true);
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::experimental::TlsCredentials(options);
  if (!credentials) return Internal("gRPC refused the TLS channel options (--tls-ca/--tls-client-cert)");
  if (o.token_file.empty()) return credentials;
  GRACE_ASSIGN_OR_RETURN(const std::string token, ReadToken(o.token_file));
  return grpc::CompositeChannelCredentials(credentials, grpc::AccessTokenCredentials(token));
}

void AddChannelSecurityArgs(const ChannelSecurityOptions& o, grpc::ChannelArguments* args) {
  if (o.tls() && !o.tls_server_name.empty()) args->SetSslTargetNameOverride(o.tls_server_name);
}

Caller CallerOf(const grpc::ServerContextBase& context) {
  Caller caller;
  const std::shared_ptr<const grpc::AuthContext> auth = context.auth_context();
  if (!auth) return caller;
  const auto id = auth->FindPropertyValues(kClientIdProperty);
  if (!id.empty()) {
    caller.authenticated = true;
    caller.client_id.assign(id.front().data(), id.front().size());
    const auto permissions = auth->FindPropertyValues(kPermissionsProperty);
    auto parsed = permissions.empty() ? StatusOr<security::PermissionSet>(InvalidArgument("none"))
                                      : security::PermissionSet::Parse(
                                            std::string_view(permissions.front().data(), permissions.front().size()));
    caller.permissions = parsed.ok() ? *parsed : security::PermissionSet();
    return caller;
  }
  for (const char* property : {kSanProperty, kCommonNameProperty}) {
    const auto names = auth->FindPropertyValues(property);
    if (!names.empty()) {
      caller.client_id.assign(names.front().data(), names.front().size());
      break;
    }
  }
  return caller;
}

}  // namespace grace::rpc
