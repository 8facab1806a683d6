#include "common/security/client_table.h"

#include <fstream>
#include <sstream>

namespace grace::security {
namespace {

constexpr size_t kMaxTableBytes = 1 << 20;
constexpr size_t kMaxClientIdBytes = 128;

std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

bool ValidClientId(std::string_view id) {
  if (id.empty() || id.size() > kMaxClientIdBytes) return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '_' || c == '.' || c == '@';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

size_t ClientTable::ClientIndex(std::string_view id) {
  for (size_t i = 0; i < clients_.size(); ++i) {
    if (clients_[i].id == id) return i;
  }
  clients_.push_back({std::string(id), {}});
  return clients_.size() - 1;
}

StatusOr<ClientTable> ClientTable::Parse(std::string_view text, std::string_view source) {
  if (text.size() > kMaxTableBytes) {
    return InvalidArgument(std::string(source) + ": larger than 1 MiB; is this a token table?");
  }
  ClientTable table;
  int line_number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    const auto fields = Fields(line);
    if (fields.empty()) continue;
    const std::string where = std::string(source) + ":" + std::to_string(line_number) + ": ";
    if (fields.size() != 3) {
      return InvalidArgument(where + "expected 'client-id credential permissions', found " +
                             std::to_string(fields.size()) + " fields");
    }
    if (!ValidClientId(fields[0])) {
      return InvalidArgument(where + "client id must be 1-128 of A-Z a-z 0-9 - _ . @");
    }
    auto permissions = PermissionSet::Parse(fields[2]);
    if (!permissions.ok()) return permissions.status().WithContext(where.substr(0, where.size() - 2));
    const std::string_view credential = fields[1];
    const size_t client = table.ClientIndex(fields[0]);
    for (int p = 0; p < kPermissionCount; ++p) {
      if (permissions->Has(static_cast<Permission>(p))) table.clients_[client].permissions.Add(static_cast<Permission>(p));
    }
    if (credential.starts_with("sha256:")) {
      // The digest's text is deliberately left out of the message.
      auto digest = ParseSha256Hex(credential.substr(7));
      if (!digest.ok()) return InvalidArgument(where + "sha256: " + digest.status().message());
      for (const TokenEntry& e : table.tokens_) {
        if (e.digest == *digest) return InvalidArgument(where + "this token is already listed for client '" +
                                                        table.clients_[e.client].id + "'");
      }
      table.tokens_.push_back({*digest, client});
    } else if (credential.starts_with("san:") && credential.size() > 4) {
      table.sans_.push_back({std::string(credential.substr(4)), client});
    } else {
      return InvalidArgument(where + "credential must be sha256:<64 hex digits> (the SHA-256 of a token) or "
                                     "san:<certificate name>");
    }
  }
  return table;
}

StatusOr<ClientTable> ClientTable::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot read --auth-tokens file " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return Parse(text.str(), path);
}

const Client* ClientTable::FindByToken(std::string_view token) const {
  const Sha256Digest digest = Sha256(token);
  const Client* found = nullptr;
  for (const TokenEntry& e : tokens_) {
    if (ConstantTimeEquals(e.digest, digest)) found = &clients_[e.client];
  }
  return found;
}

const Client* ClientTable::FindBySan(std::string_view san) const {
  for (const SanEntry& e : sans_) {
    if (e.san == san) return &clients_[e.client];
  }
  return nullptr;
}

std::string TokenLine(std::string_view client_id, std::string_view token, PermissionSet permissions) {
  return std::string(client_id) + " sha256:" + Sha256Hex(token) + " " + permissions.ToString() + "\n";
}

std::string SanLine(std::string_view client_id, std::string_view san, PermissionSet permissions) {
  return std::string(client_id) + " san:" + std::string(san) + " " + permissions.ToString() + "\n";
}

}  // namespace grace::security
