#include "common/security/permissions.h"

#include <array>

namespace grace::security {
namespace {

constexpr std::array<std::string_view, kPermissionCount> kNames = {"assess", "explain", "admin", "internal"};

PermissionSet Of(std::initializer_list<Permission> permissions) {
  PermissionSet set;
  for (Permission p : permissions) set.Add(p);
  return set;
}

MethodRule Needs(std::initializer_list<Permission> permissions) { return {Access::kPermission, Of(permissions)}; }

}  // namespace

std::string_view PermissionName(Permission permission) { return kNames[static_cast<int>(permission)]; }

StatusOr<Permission> ParsePermission(std::string_view name) {
  for (int i = 0; i < kPermissionCount; ++i) {
    if (kNames[i] == name) return static_cast<Permission>(i);
  }
  return InvalidArgument("unknown permission '" + std::string(name) + "' (known: assess, explain, admin, internal)");
}

StatusOr<PermissionSet> PermissionSet::Parse(std::string_view text) {
  PermissionSet set;
  while (!text.empty()) {
    const size_t comma = text.find(',');
    const std::string_view name = text.substr(0, comma);
    GRACE_ASSIGN_OR_RETURN(const Permission p, ParsePermission(name));
    set.Add(p);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  if (set.empty()) return InvalidArgument("no permissions given (assess, explain, admin, internal)");
  return set;
}

std::string PermissionSet::ToString() const {
  std::string out;
  for (int i = 0; i < kPermissionCount; ++i) {
    if (!Has(static_cast<Permission>(i))) continue;
    if (!out.empty()) out += ',';
    out += kNames[i];
  }
  return out.empty() ? "none" : out;
}

MethodRule RuleFor(std::string_view method) {
  const size_t slash = method.rfind('/');
  if (method.size() < 2 || method[0] != '/' || slash == 0 || slash == std::string_view::npos) return {};
  const std::string_view service = method.substr(1, slash - 1);
  const std::string_view name = method.substr(slash + 1);
  if (service == "grpc.health.v1.Health") return {Access::kOpen, {}};
  if (service == "grpc.reflection.v1alpha.ServerReflection") return {Access::kAuthenticated, {}};
  if (service == "grace.v1.OrchestratorService") {
    if (name == "Assess" || name == "AssessBatch" || name == "AssessStream") return Needs({Permission::kAssess});
    if (name == "Explain") return Needs({Permission::kExplain});
    if (name == "GetModelInfo") return {Access::kAuthenticated, {}};
    if (name == "ForgetUser" || name == "ListMemory") return Needs({Permission::kAdmin});
    return {};
  }
  if (service == "grace.v1.GateService" || service == "grace.v1.LlmService" ||
      service == "grace.v1.AutoencoderService") {
    if (name == "GetModelInfo" || name == "GetCacheStats") return Needs({Permission::kInternal, Permission::kAdmin});
    return Needs({Permission::kInternal});
  }
  return {};
}

}  // namespace grace::security
