#include "common/memory/memory_store.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <nlohmann/json.hpp>

#include "common/store/store_spec.h"

namespace grace::memory {

StatusOr<std::unique_ptr<MemoryStore>> OpenSqliteMemory(const std::string& path, MemoryLimits limits);
StatusOr<std::unique_ptr<MemoryStore>> OpenRedisMemory(const store::StoreSpec& spec, MemoryLimits limits,
                                                       std::string key_prefix);

StatusOr<std::unique_ptr<MemoryStore>> OpenMemoryStore(std::string_view spec, MemoryLimits limits,
                                                       std::string_view flag, std::string key_prefix,
                                                       std::string redis_password) {
  if (limits.per_user_cap < 1) {
    return InvalidArgument("memory per-user cap " + std::to_string(limits.per_user_cap) + " must be at least 1");
  }
  if (limits.ttl_ms < 0) return InvalidArgument("memory TTL " + std::to_string(limits.ttl_ms) + " ms is negative");
  GRACE_ASSIGN_OR_RETURN(store::StoreSpec parsed, store::ParseStoreSpec(spec, flag));
  if (parsed.password.empty()) parsed.password = std::move(redis_password);
  switch (parsed.kind) {
    case store::StoreSpec::Kind::kNone: return std::unique_ptr<MemoryStore>();
    case store::StoreSpec::Kind::kSqlite: return OpenSqliteMemory(parsed.path, limits);
    case store::StoreSpec::Kind::kRedis: return OpenRedisMemory(parsed, limits, std::move(key_prefix));
  }
  return std::unique_ptr<MemoryStore>();
}

std::string NewMemoryId() {
  thread_local std::mt19937_64 rng{std::random_device{}() ^ (static_cast<uint64_t>(std::random_device{}()) << 32)};
  char buf[33];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(rng()),
                static_cast<unsigned long long>(rng()));
  return buf;
}

std::string SerializeMemory(const MemoryRecord& r) {
  nlohmann::json j{{"id", r.id},
                   {"user_id", r.user_id},
                   {"scene_id", r.scene_id},
                   {"features", r.features},
                   {"labels", r.labels},
                   {"created_unix_ms", r.created_unix_ms}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

StatusOr<MemoryRecord> ParseMemory(std::string_view json, std::string_view where) {
  const std::string w(where);
  const nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return DataLoss(w + ": not a JSON object");
  MemoryRecord r;
  try {
    r.id = j.at("id").get<std::string>();
    r.user_id = j.at("user_id").get<std::string>();
    r.scene_id = j.value("scene_id", std::string());
    r.features = j.at("features").get<std::vector<double>>();
    const auto labels = j.at("labels").get<std::vector<double>>();
    if (labels.size() != static_cast<size_t>(core::kCategoryCount)) {
      return DataLoss(w + ": labels has " + std::to_string(labels.size()) + " values, expected 7");
    }
    for (int c = 0; c < core::kCategoryCount; ++c) r.labels[c] = labels[static_cast<size_t>(c)];
    r.created_unix_ms = j.at("created_unix_ms").get<int64_t>();
  } catch (const std::exception& e) {
    return DataLoss(w + ": " + e.what());
  }
  return r;
}

}  // namespace grace::memory
