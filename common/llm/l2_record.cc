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

StatusOr<std::unique_ptr<L2Cache>> OpenL2Cache(std::string_view spec) {
  GRACE_ASSIGN_OR_RETURN(const store::StoreSpec parsed, store::ParseStoreSpec(spec, "--cache-l2"));
  switch (parsed.kind) {
    case store::StoreSpec::Kind::kNone: return std::unique_ptr<L2Cache>();
    case store::StoreSpec::Kind::kSqlite: return OpenSqliteCache(parsed.path);
    case store::StoreSpec::Kind::kRedis: return OpenRedisCache(parsed.host, parsed.port, parsed.db);
  }
  return std::unique_ptr<L2Cache>();
}

}  // namespace grace::llm
