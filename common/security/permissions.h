// Who may call which method. Every gRPC method of the four services maps to
// the permission it needs; a method missing from the table is refused (fail
// closed), so adding an RPC forces a decision here.
//
//   assess    OrchestratorService Assess, AssessBatch, AssessStream
//   explain   OrchestratorService Explain
//   admin     model details in GetModelInfo, cache statistics, memory
//             administration (ForgetUser, ListMemory)
//   internal  every method of GateService, LlmService and
//             AutoencoderService: the orchestrator's identity only
// Health checks are open (probes carry no credentials); reflection and the
// orchestrator's GetModelInfo need any known client.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common/core/status.h"

namespace grace::security {

enum class Permission : uint8_t { kAssess = 0, kExplain = 1, kAdmin = 2, kInternal = 3 };
inline constexpr int kPermissionCount = 4;

std::string_view PermissionName(Permission permission);
StatusOr<Permission> ParsePermission(std::string_view name);

class PermissionSet {
 public:
  PermissionSet() = default;
  static PermissionSet All() { return PermissionSet((1u << kPermissionCount) - 1); }
  // "assess,explain"; INVALID_ARGUMENT naming the unknown one.
  static StatusOr<PermissionSet> Parse(std::string_view comma_separated);

  void Add(Permission p) { bits_ |= 1u << static_cast<int>(p); }
  bool Has(Permission p) const { return bits_ & (1u << static_cast<int>(p)); }
  bool Intersects(PermissionSet other) const { return (bits_ & other.bits_) != 0; }
  bool empty() const { return bits_ == 0; }
  // "assess,explain" (table order); "none" when empty.
  std::string ToString() const;
  bool operator==(const PermissionSet&) const = default;

 private:
  explicit PermissionSet(uint32_t bits) : bits_(bits) {}
  uint32_t bits_ = 0;
};

enum class Access {
  kOpen,           // no credentials needed (health checks)
  kAuthenticated,  // any client in the table
  kPermission,     // a client with one of `any_of`
  kDenied,         // not in the table: refused
};

struct MethodRule {
  Access access = Access::kDenied;
  PermissionSet any_of;
};

// method is the HTTP/2 path, "/grace.v1.OrchestratorService/Assess".
MethodRule RuleFor(std::string_view method);

}  // namespace grace::security
