#include "services/orchestrator/backend_call.h"

namespace grace::services::orchestrator {

Deadline DeadlineFor(const grpc::CallbackServerContext& context, std::chrono::milliseconds default_timeout) {
  return DeadlineFor(context.deadline(), default_timeout);
}

Deadline DeadlineFor(Deadline client, std::chrono::milliseconds default_timeout) {
  const Deadline now = std::chrono::system_clock::now();
  // An unset deadline reads as a time centuries away.
  if (client > now + std::chrono::hours(24 * 365)) return now + default_timeout;
  return client;
}

}  // namespace grace::services::orchestrator
