#include "services/orchestrator/interaction_flags.h"

#include <cmath>

namespace grace::services::orchestrator {
namespace {

constexpr double kDayMs = 24.0 * 3600 * 1000;

}  // namespace

void AddInteractionFlags(CLI::App& app, InteractionOptions& o) {
  app.add_flag("--questions,!--no-questions", o.questions,
               "Rank yes/no questions by value of information on ROUTE_UNCERTAIN_NEEDS_EXPLANATION (one "
               "autoencoder Whatif call per group)")
      ->envname("GRACE_QUESTIONS")
      ->capture_default_str();
  app.add_option("--max-questions", o.max_questions, "Questions returned per uncertain scene, best first")
      ->envname("GRACE_MAX_QUESTIONS")
      ->check(CLI::Range(1, 7))
      ->capture_default_str();
  app.add_option("--memory", o.memory,
                 "Preference memory: none | sqlite:PATH (embedded, survives restarts) | "
                 "redis://[:PASSWORD@]HOST:PORT[/DB] (shared by several orchestrators)")
      ->envname("GRACE_MEMORY")
      ->capture_default_str();
  app.add_option("--memory-password-file", o.memory_password_file,
                 "File whose first line is the memory's Redis password (when --memory has none; never logged)")
      ->envname("GRACE_MEMORY_PASSWORD_FILE");
  app.add_option_function<double>(
         "--memory-ttl-days", [&o](double d) { o.limits.ttl_ms = static_cast<int64_t>(std::llround(d * kDayMs)); },
         "Memories older than this are neither used nor listed (0 = forever) [365]")
      ->envname("GRACE_MEMORY_TTL_DAYS")
      ->check(CLI::Range(0.0, 36500.0));
  app.add_option("--memory-per-user-cap", o.limits.per_user_cap, "Newest memories kept per user")
      ->envname("GRACE_MEMORY_PER_USER_CAP")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--memory-k", o.recall.k, "Nearest remembered scenes a memory correction uses")
      ->envname("GRACE_MEMORY_K")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--memory-max-distance", o.recall.max_distance,
                 "RMS distance per scaled gate feature beyond which a remembered scene is not similar")
      ->envname("GRACE_MEMORY_MAX_DISTANCE")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option_function<double>(
         "--memory-half-life-days",
         [&o](double d) { o.recall.half_life_ms = static_cast<int64_t>(std::llround(d * kDayMs)); },
         "A memory's weight halves every this many days (0 = no decay) [30]")
      ->envname("GRACE_MEMORY_HALF_LIFE_DAYS")
      ->check(CLI::Range(0.0, 36500.0));
  app.add_option("--max-user-id-bytes", o.max_user_id_bytes, "Longest AssessRequest.user_id accepted")
      ->envname("GRACE_MAX_USER_ID_BYTES")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
}

}  // namespace grace::services::orchestrator
