// `grace batch`: scores many scenes through the orchestrator and writes one
// JSONL record per scene. Resumable (scenes already answered in the output
// are skipped), crash-safe (each record is flushed as it is written), retries
// transient errors with backoff.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"
#include "grace/v1/orchestrator.pb.h"
#include "tools/grace/client/scene_file.h"

namespace grace::client {

struct BatchOptions {
  std::string orchestrator;  // address list or dns:/// name
  rpc::ChannelSecurityOptions security{};  // TLS, client certificate, token
  std::string out_path;      // JSONL, appended
  int concurrency = 4;       // calls in flight
  int batch_size = 64;       // scenes per AssessBatch call; 1 = unary Assess
  int deadline_ms = 30000;   // per call
  int max_attempts = 5;      // per call / per scene, transient errors only
  bool progress = true;
};

struct BatchSummary {
  int64_t scenes_total = 0;     // distinct scenes in the input
  int64_t skipped_done = 0;     // already answered in the output (resume)
  int64_t scored = 0;           // answered in this run
  int64_t failed = 0;           // got an error record in this run
  int64_t retries = 0;          // calls or items sent again after a transient error
  std::map<std::string, int64_t> routes;  // route name -> count (this run)
  std::map<std::string, int64_t> errors;  // code name -> count (this run)
  std::map<std::string, double> mean_final;  // action key -> mean final score (this run)
  std::map<std::string, int64_t> final_count;  // action key -> scenes scored for it
  double wall_seconds = 0;
  double scenes_per_second = 0;

  nlohmann::json ToJson() const;
  std::string ToText() const;
};

// Makes `out_path` ready to resume and returns the scene ids that already
// have a record without error (missing file = none). A torn last line (a
// crash while writing) is cut off so the file stays valid JSONL. Records
// keyed by scene id: for a scene in `retry_ids` that has no good record, its
// error records are dropped (it is asked again and gets one new record), and
// a second good record of a scene is dropped, so the file ends with exactly
// one record per scene. The file is rewritten (temp file + rename) only when
// something was dropped.
StatusOr<std::vector<std::string>> ResumeOutput(const std::string& out_path,
                                                const std::vector<std::string>& retry_ids);

// The input file's fingerprint kept next to the output (`<out>.input`), so a
// resumed run notices that --in changed since the output was started (its
// records would then mix two inputs): FAILED_PRECONDITION naming both unless
// allow_changed (then the fingerprint is replaced).
Status CheckInputUnchanged(const std::string& in_path, const std::string& out_path, bool allow_changed);

// Runs every request whose scene id is not yet completed in the output, and
// writes an INVALID_ARGUMENT error record for each rejected scene (one that
// could not be read into a request). Fails (without writing) only when the
// output cannot be opened or the orchestrator address is malformed;
// per-scene failures are error records and counted in the summary.
StatusOr<BatchSummary> RunBatch(const std::vector<grace::v1::AssessRequest>& requests, const BatchOptions& options,
                                const std::vector<RejectedScene>& rejected = {});

// Transient codes worth another attempt: UNAVAILABLE, RESOURCE_EXHAUSTED,
// ABORTED, DEADLINE_EXCEEDED (a replica that died with the call).
bool IsTransient(int grpc_code);

}  // namespace grace::client
