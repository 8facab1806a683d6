#include "common/store/store_spec.h"

#include <fstream>

namespace grace::store {

std::string RedactStoreSpec(std::string_view spec) {
  if (spec.rfind("redis://", 0) != 0) return std::string(spec);
  const std::string rest(spec.substr(8));
  const auto at = rest.rfind('@');
  if (at == std::string::npos) return std::string(spec);
  return "redis://***@" + rest.substr(at + 1);
}

StatusOr<std::string> ReadPasswordFile(const std::string& path, std::string_view flag) {
  std::ifstream in(path);
  if (!in) return FailedPrecondition(std::string(flag) + " " + path + " cannot be read");
  std::string password;
  std::getline(in, password);
  while (!password.empty() && (password.back() == '\r' || password.back() == ' ')) password.pop_back();
  return password;
}

StatusOr<StoreSpec> ParseStoreSpec(std::string_view spec, std::string_view flag) {
  StoreSpec out;
  const std::string f(flag), s = RedactStoreSpec(spec);
  if (spec.empty() || spec == "none") return out;
  if (spec.rfind("sqlite:", 0) == 0) {
    out.kind = StoreSpec::Kind::kSqlite;
    out.path = std::string(spec.substr(7));
    if (out.path.empty()) return InvalidArgument(f + " sqlite: needs a path (sqlite:/var/lib/grace/file.sqlite)");
    return out;
  }
  if (spec.rfind("redis://", 0) == 0) {
    out.kind = StoreSpec::Kind::kRedis;
    std::string rest(spec.substr(8));
    // [[USER]:PASSWORD@]: Redis 6 ACL users are not used; the password is.
    if (auto at = rest.rfind('@'); at != std::string::npos) {
      const std::string auth = rest.substr(0, at);
      const auto colon = auth.find(':');
      out.password = colon == std::string::npos ? auth : auth.substr(colon + 1);
      rest = rest.substr(at + 1);
    }
    if (auto slash = rest.find('/'); slash != std::string::npos) {
      try {
        out.db = std::stoi(rest.substr(slash + 1));
      } catch (...) {
        return InvalidArgument(f + " '" + s + "': database after '/' must be a number");
      }
      rest = rest.substr(0, slash);
    }
    auto colon = rest.rfind(':');
    out.host = colon == std::string::npos ? rest : rest.substr(0, colon);
    if (colon != std::string::npos) {
      try {
        out.port = std::stoi(rest.substr(colon + 1));
      } catch (...) {
        return InvalidArgument(f + " '" + s + "': port must be a number");
      }
    }
    if (out.host.empty()) return InvalidArgument(f + " '" + s + "' has no host");
    return out;
  }
  return InvalidArgument(f + " '" + s + "' is not one of none, sqlite:PATH, redis://[:PASSWORD@]HOST:PORT[/DB]");
}

}  // namespace grace::store
