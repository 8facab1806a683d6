// The clients a server knows (--auth-tokens FILE). One credential per line:
//
//   # client-id   credential                     permissions
//   robot-fleet   sha256:<64 hex digits>         assess,explain
//   orchestrator  san:grace-orchestrator         internal
//   ops           sha256:<64 hex digits>         admin
//
// `sha256:` is the SHA-256 of a bearer token (the token itself is never
// stored); `san:` is a DNS or URI subject alternative name of a client
// certificate that stands for a token under mTLS. A client may have several
// lines (token rotation: old and new token side by side); its permissions
// are the union of its lines.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"
#include "common/security/digest.h"
#include "common/security/permissions.h"

namespace grace::security {

struct Client {
  std::string id;
  PermissionSet permissions;
};

class ClientTable {
 public:
  // source names the file in errors ("tokens.txt:3: ...").
  static StatusOr<ClientTable> Parse(std::string_view text, std::string_view source);
  static StatusOr<ClientTable> Load(const std::string& path);

  // The client whose token this is, or nullptr. Compares against every
  // entry in constant time per entry.
  const Client* FindByToken(std::string_view token) const;
  // The client a certificate name stands for, or nullptr.
  const Client* FindBySan(std::string_view san) const;
  size_t size() const { return clients_.size(); }

 private:
  struct TokenEntry {
    Sha256Digest digest;
    size_t client;
  };
  struct SanEntry {
    std::string san;
    size_t client;
  };
  size_t ClientIndex(std::string_view id);

  std::vector<Client> clients_;
  std::vector<TokenEntry> tokens_;
  std::vector<SanEntry> sans_;
};

// One line of the file for a token (what `grace up --tls` writes).
std::string TokenLine(std::string_view client_id, std::string_view token, PermissionSet permissions);
std::string SanLine(std::string_view client_id, std::string_view san, PermissionSet permissions);

}  // namespace grace::security
