#include "tools/grace/client/scene_flags.h"

#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/api/convert.h"
#include "common/core/schema.h"
#include "common/data/csv/csv.h"
#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/scene_file.h"

namespace grace::client {

using nlohmann::json;

StatusOr<core::Labels> ParseLabelFlag(const std::string& text) {
  core::Labels labels = core::NeutralLabels();
  for (const std::string& pair : SplitList(text, ',')) {
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    if (eq == std::string::npos) return InvalidArgument("--labels: '" + pair + "' is not category=value");
    const std::string key = pair.substr(0, eq), value = pair.substr(eq + 1);
    auto cat = core::ParseCategory(key);
    if (!cat.ok()) return InvalidArgument("--labels: unknown category '" + key + "'");
    const auto& spec = core::Categories()[static_cast<int>(*cat)];
    int v;
    if (value == spec.positive || value == "+1" || value == "1") {
      v = 1;
    } else if (value == spec.negative || value == "-1") {
      v = -1;
    } else if (value == "0" || value == "none") {
      v = 0;
    } else {
      return InvalidArgument(fmt::format("--labels: {}={} is not -1, 0, +1, {} or {}", key, value, spec.positive,
                                         spec.negative));
    }
    labels[static_cast<int>(*cat)] = core::EncodeLabel(v);
  }
  return labels;
}

StatusOr<grace::v1::AssessRequest> AssessRequestFromFlags(const SceneFlags& a) {
  if (!a.json_in.empty()) {
    GRACE_ASSIGN_OR_RETURN(const std::string text, data::ReadFileToString(a.json_in));
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded()) return InvalidArgument(a.json_in + ": not valid JSON");
    return AssessRequestFromJson(j, a.json_in);
  }
  grace::v1::AssessRequest req;
  if (!a.from.empty()) {
    GRACE_ASSIGN_OR_RETURN(const SceneFile file, ReadSceneFile(a.from));
    const grace::v1::AssessRequest* found = nullptr;
    for (const auto& r : file.requests) {
      if (a.scene_id == "cli" || r.scene().scene_id() == a.scene_id) {
        found = &r;
        break;
      }
    }
    if (!found) return NotFound("scene '" + a.scene_id + "' is not in " + a.from);
    *req.mutable_scene() = found->scene();
    if (a.labels.empty() && a.text.empty()) *req.mutable_explanation() = found->explanation();
  }
  auto* scene = req.mutable_scene();
  if (a.from.empty()) scene->set_scene_id(a.scene_id);
  if (!a.robot.empty()) {
    auto robot = core::ParseRobot(a.robot);
    if (!robot.ok()) return InvalidArgument("--robot: " + robot.status().message());
    scene->set_robot(api::RobotToProto(*robot));
  }
  if (!a.features.empty() && !a.feature_pairs.empty()) return InvalidArgument("give --features or --feature, not both");
  if (a.from.empty() && a.features.empty() && a.feature_pairs.empty()) {
    return InvalidArgument("no scene: give --features, --feature, --from or --json");
  }
  for (const std::string& v : SplitList(a.features, ',')) {
    auto d = data::ParseDouble(v);
    if (!d) return InvalidArgument("--features: '" + v + "' is not a number");
    scene->add_features(*d);
  }
  for (const std::string& pair : a.feature_pairs) {
    const auto eq = pair.find('=');
    auto d = eq == std::string::npos ? std::nullopt : data::ParseDouble(pair.substr(eq + 1));
    if (!d) return InvalidArgument("--feature: '" + pair + "' is not name=number");
    (*scene->mutable_features_by_name())[pair.substr(0, eq)] = *d;
  }
  if (!a.labels.empty()) {
    GRACE_ASSIGN_OR_RETURN(const core::Labels labels, ParseLabelFlag(a.labels));
    api::LabelsToProto(labels, std::nullopt, req.mutable_explanation()->mutable_labels());
  } else if (!a.text.empty()) {
    req.mutable_explanation()->set_text(a.text);
  }
  for (const std::string& name : a.actions) {
    auto action = core::ParseAction(name, SceneUsesCircle(req.scene()));
    if (!action.ok()) return InvalidArgument("--action: " + action.status().message());
    req.add_actions(api::ActionToProto(*action));
  }
  return req;
}

}  // namespace grace::client
