// One scene given on the command line (`grace assess`, `grace
// explain-scores`): from --json, from a scene file (--from), or from
// --features / --feature, with --robot, explanation text or labels and
// actions.
#pragma once

#include <string>
#include <vector>

#include "common/core/explanation.h"
#include "common/core/status.h"
#include "grace/v1/orchestrator.pb.h"
#include "tools/grace/client/cli_flags.h"

namespace grace::client {

struct SceneFlags {
  std::string orchestrator, json_in, from, features, robot, scene_id = "cli", text, labels, output = "text";
  std::vector<std::string> feature_pairs, actions;
  int deadline_ms = 10000;
  ClientSecurity security{};
};

// "robot_proximity=close,safety=-1": a value -1/0/+1 or a pole name.
StatusOr<core::Labels> ParseLabelFlag(const std::string& text);

// The AssessRequest the flags describe; INVALID_ARGUMENT naming the flag.
StatusOr<grace::v1::AssessRequest> AssessRequestFromFlags(const SceneFlags& flags);

}  // namespace grace::client
