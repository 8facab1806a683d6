#include "common/store/store_spec.h"

namespace grace::store {

StatusOr<StoreSpec> ParseStoreSpec(std::string_view spec, std::string_view flag) {
  StoreSpec out;
  const std::string f(flag), s(spec);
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
  return InvalidArgument(f + " '" + s + "' is not one of none, sqlite:PATH, redis://HOST:PORT[/DB]");
}

}  // namespace grace::store
