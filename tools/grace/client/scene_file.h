// Reads scenes to assess from files: the MANNERS-DB CSV layout (one row per
// annotator, `Stamp` = scene id), the project's own CSV or JSONL dataset
// format (one row per annotation) and JSONL scene files (one AssessRequest per
// line, flat or in the proto JSON mapping). Rows of one scene are merged into
// one request: the first row's features and, when present, its explanation.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/core/status.h"
#include "grace/v1/orchestrator.pb.h"

namespace grace::client {

// A scene of the file that cannot be sent (its id or a field is not valid
// UTF-8, a field has the wrong type): `grace batch` writes an error record
// for it instead of stopping the whole file.
struct RejectedScene {
  std::string scene_id;  // invalid bytes written as \xNN (core::EscapeInvalidUtf8)
  std::string message;   // names file, line and field
};

struct SceneFile {
  std::string path;
  std::string format;  // "csv" or "jsonl"
  // One request per distinct scene id, in order of first appearance.
  std::vector<grace::v1::AssessRequest> requests;
  std::vector<RejectedScene> rejected;
  int rows = 0;        // data rows / lines read
  int duplicates = 0;  // rows that repeated a scene id already read
};

// Detects the format by extension (.jsonl/.ndjson/.json = JSONL, else CSV).
// Errors are INVALID_ARGUMENT naming file, line and column or field. A row
// whose scene id is known but which cannot become a request is in rejected;
// one without an id (not JSON, no id column value) fails the read.
StatusOr<SceneFile> ReadSceneFile(const std::string& path);

// One JSON object as an AssessRequest. Accepted forms:
//   {"scene": {...proto JSON...}, "explanation": {...}, "actions": [...]}
//   {"scene_id": "s1", "robot": "pepper", "features": [29 numbers] |
//    {"number_of_people": 2, ...}, "explanation_text": "...",
//    "labels": [7 encoded values] | {"human_state": 0, ...} }
// `where` ("scenes.jsonl:12") prefixes error messages.
StatusOr<grace::v1::AssessRequest> AssessRequestFromJson(const nlohmann::json& object, std::string_view where);

// Scene ids listed in a file, for --only: a CSV with a stamp_id, scene_id or
// Stamp column (e.g. the MANNERS-DB LLM result files), or one id per line.
StatusOr<std::vector<std::string>> ReadSceneIds(const std::string& path);

// Whether the scene is a circle scene, when its features say (they may be
// incomplete before validation): resolves MANNERS-DB's shared 8th action
// name in core::ParseAction.
std::optional<bool> SceneUsesCircle(const grace::v1::Scene& scene);

}  // namespace grace::client
