#include <nlohmann/json.hpp>

#include "common/llm/l2_cache.h"
#include "common/store/store_spec.h"

namespace grace::llm {

std::string SerializeRecord(const CacheRecord& r) {
  nlohmann::json j{{"key", r.Key().Hex()}, {"model_id", r.model_id}, {"template", r.template_key},
                   {"k", r.k},           {"prompt", r.prompt},     {"created_unix_ms", r.created_unix_ms}};
  j["topk"] = nlohmann::json::parse(SerializeTopK(r.topk));
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

StatusOr<CacheRecord> ParseRecord(std::string_view json, std::string_view where) {
  nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  const std::string w(where);
  if (j.is_discarded() || !j.is_object()) return DataLoss(w + ": not a JSON object");
  for (const char* field : {"model_id", "template", "prompt"}) {
    if (!j.contains(field) || !j[field].is_string()) return DataLoss(w + ": missing string field '" + field + "'");
  }
  if (!j.contains("k") || !j["k"].is_number_integer()) return DataLoss(w + ": missing integer field 'k'");
  if (!j.contains("topk")) return DataLoss(w + ": missing field 'topk'");
  CacheRecord r;
  r.model_id = j["model_id"].get<std::string>();
  r.template_key = j["template"].get<std::string>();
  r.prompt = j["prompt"].get<std::string>();
  r.k = j["k"].get<int>();
  if (j.contains("created_unix_ms") && j["created_unix_ms"].is_number_integer()) {
    r.created_unix_ms = j["created_unix_ms"].get<int64_t>();
  }
  GRACE_ASSIGN_OR_RETURN(r.topk, ParseTopK(j["topk"].dump(), w + ".topk"));
  if (j.contains("key") && j["key"].is_string() && j["key"].get<std::string>() != r.Key().Hex()) {
    return DataLoss(w + ": key " + j["key"].get<std::string>() + " does not match the record's fields (" +
                    r.Key().Hex() + ")");
  }
  return r;
}

std::string RedactL2Spec(std::string_view spec) { return store::RedactStoreSpec(spec); }

StatusOr<std::unique_ptr<L2Cache>> OpenL2Cache(std::string_view spec, const L2Options& options) {
  if (spec.empty() || spec == "none") return std::unique_ptr<L2Cache>();
  if (spec.rfind("sqlite:", 0) == 0) {
    std::string path(spec.substr(7));
    if (path.empty()) return InvalidArgument("--cache-l2 sqlite: needs a path (sqlite:/var/cache/grace/llm.sqlite)");
    return OpenSqliteCache(path);
  }
  const std::string shown = RedactL2Spec(spec);
  if (spec.rfind("redis://", 0) == 0) {
    std::string rest(spec.substr(8));
    RedisTarget target;
    target.password = options.redis_password;
    // redis://[[USER]:PASSWORD@]HOST:PORT[/DB]
    if (auto at = rest.rfind('@'); at != std::string::npos) {
      const std::string auth = rest.substr(0, at);
      const auto colon = auth.find(':');
      target.password = colon == std::string::npos ? auth : auth.substr(colon + 1);
      rest = rest.substr(at + 1);
    }
    if (auto slash = rest.find('/'); slash != std::string::npos) {
      try {
        target.db = std::stoi(rest.substr(slash + 1));
      } catch (...) {
        return InvalidArgument("--cache-l2 '" + shown + "': database after '/' must be a number");
      }
      rest = rest.substr(0, slash);
    }
    auto colon = rest.rfind(':');
    target.host = colon == std::string::npos ? rest : rest.substr(0, colon);
    if (colon != std::string::npos) {
      try {
        target.port = std::stoi(rest.substr(colon + 1));
      } catch (...) {
        return InvalidArgument("--cache-l2 '" + shown + "': port must be a number");
      }
    }
    if (target.host.empty()) return InvalidArgument("--cache-l2 '" + shown + "' has no host");
    return OpenRedisCache(target, options);
  }
  return InvalidArgument("--cache-l2 '" + shown +
                         "' is not one of none, sqlite:PATH, redis://[:PASSWORD@]HOST:PORT[/DB]");
}

}  // namespace grace::llm
