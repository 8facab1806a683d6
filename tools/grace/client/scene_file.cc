#include "tools/grace/client/scene_file.h"

#include <google/protobuf/util/json_util.h>

#include <array>
#include <cmath>
#include <fstream>
#include <optional>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "common/api/convert.h"
#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/core/utf8.h"
#include "common/data/csv/csv.h"

namespace grace::client {
namespace {

using nlohmann::json;

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Column names a scene id / robot / explanation may have in the supported
// CSV layouts (MANNERS-DB: Stamp; the project's format: scene_id, robot,
// explanation_text, one column per category).
constexpr std::array<std::string_view, 4> kIdColumns = {"Stamp", "scene_id", "stamp_id", "id"};
constexpr std::array<std::string_view, 2> kTextColumns = {"explanation_text", "explanation"};

std::optional<int> FirstColumn(const data::CsvTable& t, std::span<const std::string_view> names) {
  for (auto n : names) {
    if (auto c = t.Column(n)) return c;
  }
  return std::nullopt;
}

std::optional<int> CategoryColumn(const data::CsvTable& t, std::string_view key) {
  const std::string k(key);
  for (const std::string& name : {k, "label_" + k, "expl_" + k, "explanation_" + k, "e_" + k}) {
    if (auto c = t.Column(name)) return c;
  }
  return std::nullopt;
}

void SetLabels(const core::Labels& labels, grace::v1::Explanation* expl) {
  api::LabelsToProto(labels, std::nullopt, expl->mutable_labels());
}

StatusOr<core::Robot> RobotFromText(std::string_view text, std::string_view where) {
  if (text.empty() || text == "0" || Lower(text) == "none" || Lower(text) == "unspecified") {
    return core::Robot::kUnspecified;
  }
  if (auto n = data::ParseDouble(text)) {
    const int i = static_cast<int>(*n);
    if (i == *n && i >= 0 && i <= core::kRobotCount) return static_cast<core::Robot>(i);
  }
  std::string name = Lower(text);
  if (name.rfind("robot_", 0) == 0) name = name.substr(6);
  auto r = core::ParseRobot(name);
  if (!r.ok()) return InvalidArgument(std::string(where) + ": robot '" + std::string(text) + "' is not pepper, nao or pr2");
  return r;
}

StatusOr<grace::v1::AssessRequest> CsvRowRequest(
    const data::CsvTable& table, const data::CsvRecord& row, int id_col,
    const std::array<int, core::kSceneFeatureCount>& feature_cols, std::optional<int> robot_col,
    std::optional<int> text_col, const std::array<std::optional<int>, core::kCategoryCount>& label_cols,
    bool any_label);

StatusOr<SceneFile> ReadCsvScenes(const std::string& path) {
  GRACE_ASSIGN_OR_RETURN(const auto table, data::ReadCsvFile(path));
  SceneFile out{path, "csv", {}, {}, 0, 0};
  auto id_col = FirstColumn(table, kIdColumns);
  if (!id_col) return InvalidArgument(path + ": no scene id column (Stamp, scene_id, stamp_id or id)");
  std::array<int, core::kSceneFeatureCount> feature_cols{};
  for (int i = 0; i < core::kSceneFeatureCount; ++i) {
    const auto& spec = core::SceneFeatures()[i];
    auto c = table.Column(spec.column);
    if (!c) c = table.Column(spec.key);
    if (!c) {
      return InvalidArgument(path + ": missing feature column '" + std::string(spec.column) + "' (or '" +
                             std::string(spec.key) + "')");
    }
    feature_cols[i] = *c;
  }
  const auto robot_col = table.Column("robot");
  const auto text_col = FirstColumn(table, kTextColumns);
  std::array<std::optional<int>, core::kCategoryCount> label_cols;
  bool any_label = false;
  for (int c = 0; c < core::kCategoryCount; ++c) {
    label_cols[c] = CategoryColumn(table, core::Categories()[c].key);
    any_label = any_label || label_cols[c].has_value();
  }
  std::unordered_set<std::string> seen;
  for (const auto& row : table.rows) {
    ++out.rows;
    const std::string& id = row.fields[*id_col];
    if (id.empty()) return table.CellError(row, *id_col, "is an empty scene id");
    if (!seen.insert(id).second) {
      ++out.duplicates;
      continue;
    }
    // This row's scene fails alone from here on (an error record), the rest
    // of the file goes on.
    StatusOr<grace::v1::AssessRequest> req = CsvRowRequest(table, row, *id_col, feature_cols, robot_col, text_col,
                                                           label_cols, any_label);
    if (!req.ok()) {
      out.rejected.push_back({core::EscapeInvalidUtf8(id), req.status().message()});
      continue;
    }
    out.requests.push_back(std::move(*req));
  }
  return out;
}

StatusOr<grace::v1::AssessRequest> CsvRowRequest(
    const data::CsvTable& table, const data::CsvRecord& row, int id_col,
    const std::array<int, core::kSceneFeatureCount>& feature_cols, std::optional<int> robot_col,
    std::optional<int> text_col, const std::array<std::optional<int>, core::kCategoryCount>& label_cols,
    bool any_label) {
  const std::string& id = row.fields[id_col];
  if (!core::IsValidUtf8(id)) {
    return InvalidArgument(table.Where(row, id_col) + ": scene id '" + core::EscapeInvalidUtf8(id) +
                           "' is not valid UTF-8");
  }
  {
    grace::v1::AssessRequest req;
    auto* scene = req.mutable_scene();
    scene->set_scene_id(id);
    if (robot_col) {
      GRACE_ASSIGN_OR_RETURN(const core::Robot robot,
                             RobotFromText(row.fields[*robot_col], table.Where(row, *robot_col)));
      scene->set_robot(api::RobotToProto(robot));
    }
    for (int i = 0; i < core::kSceneFeatureCount; ++i) {
      // NaN and out-of-range values are the server's to reject (the batch
      // records them as per-scene errors); a non-number is rejected here.
      auto v = data::ParseDouble(row.fields[feature_cols[i]]);
      if (!v) return table.CellError(row, feature_cols[i], "is not a number");
      scene->add_features(*v);
    }
    if (any_label) {
      core::Labels labels = core::NeutralLabels();
      bool given = false;
      for (int c = 0; c < core::kCategoryCount; ++c) {
        if (!label_cols[c] || row.fields[*label_cols[c]].empty()) continue;
        GRACE_ASSIGN_OR_RETURN(labels[c], table.Number(row, *label_cols[c]));
        given = true;
      }
      if (given) SetLabels(labels, req.mutable_explanation());
    }
    if (text_col && !row.fields[*text_col].empty() && req.explanation().labels_size() == 0) {
      if (!core::IsValidUtf8(row.fields[*text_col])) {
        return InvalidArgument(table.Where(row, *text_col) + ": explanation text is not valid UTF-8");
      }
      req.mutable_explanation()->set_text(row.fields[*text_col]);
    }
    return req;
  }
}

StatusOr<core::Labels> LabelsFromJson(const json& j, const std::string& where) {
  core::Labels labels = core::NeutralLabels();
  if (j.is_array()) {
    if (j.size() != core::kCategoryCount) {
      return InvalidArgument(where + ".labels has " + std::to_string(j.size()) + " values, expected 7");
    }
    for (int c = 0; c < core::kCategoryCount; ++c) {
      if (!j[c].is_number()) return InvalidArgument(where + ".labels[" + std::to_string(c) + "] is not a number");
      labels[c] = j[c].get<double>();
    }
    return labels;
  }
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      auto cat = core::ParseCategory(key);
      if (!cat.ok()) return InvalidArgument(where + ".labels: unknown category '" + key + "'");
      if (!value.is_number()) return InvalidArgument(where + ".labels." + key + " is not a number");
      labels[static_cast<int>(*cat)] = value.get<double>();
    }
    return labels;
  }
  return InvalidArgument(where + ".labels must be an array of 7 numbers or an object by category");
}

// The scene id a JSONL object names (as AssessRequestFromJson reads it), or
// "" when it names none.
std::string SceneIdOf(const json& j) {
  if (!j.is_object()) return "";
  if (j.contains("scene") && j["scene"].is_object() && j["scene"].contains("scene_id") &&
      j["scene"]["scene_id"].is_string()) {
    return j["scene"]["scene_id"].get<std::string>();
  }
  for (const char* key : {"scene_id", "id", "stamp", "Stamp"}) {
    if (j.contains(key)) return j[key].is_string() ? j[key].get<std::string>() : j[key].dump();
  }
  return "";
}

}  // namespace

// AssessRequestFromJson without its exception backstop.
StatusOr<grace::v1::AssessRequest> AssessRequestFromJsonChecked(const json& j, std::string_view where_view);

StatusOr<grace::v1::AssessRequest> AssessRequestFromJson(const json& j, std::string_view where_view) {
  // The checks below name the field; the catch is the backstop for a type
  // they miss (nlohmann's get<> throws type_error, which used to end
  // `grace batch` with std::terminate).
  try {
    return AssessRequestFromJsonChecked(j, where_view);
  } catch (const json::exception& e) {
    return InvalidArgument(std::string(where_view) + ": " + e.what());
  }
}

StatusOr<grace::v1::AssessRequest> AssessRequestFromJsonChecked(const json& j, std::string_view where_view) {
  const std::string where(where_view);
  if (!j.is_object()) return InvalidArgument(where + ": expected a JSON object");
  grace::v1::AssessRequest req;
  if (j.contains("scene")) {
    google::protobuf::util::JsonParseOptions options;
    options.ignore_unknown_fields = true;
    const auto st = google::protobuf::util::JsonStringToMessage(j.dump(), &req, options);
    if (!st.ok()) return InvalidArgument(where + ": " + std::string(st.message()));
    return req;
  }
  auto* scene = req.mutable_scene();
  for (const char* key : {"scene_id", "id", "stamp", "Stamp"}) {
    if (j.contains(key)) {
      const json& v = j[key];
      scene->set_scene_id(v.is_string() ? v.get<std::string>() : v.dump());
      break;
    }
  }
  if (scene->scene_id().empty()) return InvalidArgument(where + ": no scene_id");
  if (j.contains("robot") && !j["robot"].is_null()) {
    const json& r = j["robot"];
    GRACE_ASSIGN_OR_RETURN(const core::Robot robot,
                           RobotFromText(r.is_string() ? r.get<std::string>() : r.dump(), where + ".robot"));
    scene->set_robot(api::RobotToProto(robot));
  }
  if (!j.contains("features")) return InvalidArgument(where + ": no features");
  const json& f = j["features"];
  if (f.is_array()) {
    for (size_t i = 0; i < f.size(); ++i) {
      // JSON has no NaN; null stands for it so the server can name the field.
      if (f[i].is_null()) {
        scene->add_features(std::nan(""));
      } else if (f[i].is_number()) {
        scene->add_features(f[i].get<double>());
      } else {
        return InvalidArgument(where + ".features[" + std::to_string(i) + "] is not a number");
      }
    }
  } else if (f.is_object()) {
    for (const auto& [name, value] : f.items()) {
      if (!value.is_number()) return InvalidArgument(where + ".features." + name + " is not a number");
      (*scene->mutable_features_by_name())[name] = value.get<double>();
    }
  } else {
    return InvalidArgument(where + ".features must be an array or an object");
  }
  const json* labels = nullptr;
  if (j.contains("labels")) labels = &j["labels"];
  if (j.contains("explanation") && j["explanation"].is_object()) {
    const json& e = j["explanation"];
    // {"labels": ..., "text": ...}, or the project's format: labels by category key.
    if (e.contains("labels")) {
      labels = &e["labels"];
    } else if (!e.contains("text")) {
      labels = &e;
    }
  }
  if (labels && !labels->is_null()) {
    GRACE_ASSIGN_OR_RETURN(const core::Labels given, LabelsFromJson(*labels, where));
    SetLabels(given, req.mutable_explanation());
  }
  std::string text;
  if (j.contains("explanation_text") && !j["explanation_text"].is_string() && !j["explanation_text"].is_null()) {
    return InvalidArgument(where + ".explanation_text is " + j["explanation_text"].type_name() + ", expected a string");
  }
  if (j.contains("explanation_text") && j["explanation_text"].is_string()) text = j["explanation_text"];
  if (j.contains("explanation") && j["explanation"].is_string()) text = j["explanation"];
  if (j.contains("explanation") && j["explanation"].is_object() && j["explanation"].contains("text")) {
    const json& t = j["explanation"]["text"];
    if (!t.is_string() && !t.is_null()) return InvalidArgument(where + ".explanation.text is " + t.type_name() + ", expected a string");
    if (t.is_string()) text = t.get<std::string>();
  }
  if (!text.empty() && req.explanation().labels_size() == 0) req.mutable_explanation()->set_text(text);
  if (j.contains("actions") && j["actions"].is_array()) {
    for (const auto& a : j["actions"]) {
      auto action = core::ParseAction(a.is_string() ? a.get<std::string>() : a.dump(), SceneUsesCircle(req.scene()));
      if (!action.ok()) return InvalidArgument(where + ".actions: " + action.status().message());
      req.add_actions(api::ActionToProto(*action));
    }
  }
  return req;
}

std::optional<bool> SceneUsesCircle(const grace::v1::Scene& scene) {
  auto parsed = api::SceneFromProtoUnvalidated(scene, "scene");
  if (!parsed.ok()) return std::nullopt;
  return parsed->using_circle();
}

StatusOr<SceneFile> ReadSceneFile(const std::string& path) {
  if (!(EndsWith(path, ".jsonl") || EndsWith(path, ".ndjson") || EndsWith(path, ".json"))) {
    return ReadCsvScenes(path);
  }
  std::ifstream in(path);
  if (!in) return NotFound("cannot open scene file " + path);
  SceneFile out{path, "jsonl", {}, {}, 0, 0};
  std::unordered_set<std::string> seen;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    // nlohmann refuses invalid UTF-8 anywhere in the line; with the bad
    // bytes escaped the line still names its scene, which then gets an
    // error record instead of ending the whole file.
    const bool utf8 = core::IsValidUtf8(line);
    json j = json::parse(utf8 ? line : core::EscapeInvalidUtf8(line, "\\\\x"), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return InvalidArgument(where + ": not valid JSON");
    ++out.rows;
    const std::string id = SceneIdOf(j);
    StatusOr<grace::v1::AssessRequest> req =
        utf8 ? AssessRequestFromJson(j, where)
             : StatusOr<grace::v1::AssessRequest>(InvalidArgument(
                   where + ": not valid UTF-8 (bad bytes shown as \\xNN): scene id '" + id + "'"));
    if (!req.ok() && id.empty()) return req.status();  // nothing to key an error record by
    if (!seen.insert(req.ok() ? req->scene().scene_id() : id).second) {
      ++out.duplicates;
      continue;
    }
    if (!req.ok()) {
      out.rejected.push_back({id, req.status().message()});
      continue;
    }
    out.requests.push_back(std::move(*req));
  }
  return out;
}

StatusOr<std::vector<std::string>> ReadSceneIds(const std::string& path) {
  std::vector<std::string> ids;
  std::unordered_set<std::string> seen;
  if (EndsWith(path, ".csv")) {
    GRACE_ASSIGN_OR_RETURN(const auto table, data::ReadCsvFile(path));
    auto col = FirstColumn(table, kIdColumns);
    if (!col) return InvalidArgument(path + ": no stamp_id, scene_id or Stamp column");
    for (const auto& row : table.rows) {
      if (seen.insert(row.fields[*col]).second) ids.push_back(row.fields[*col]);
    }
    return ids;
  }
  std::ifstream in(path);
  if (!in) return NotFound("cannot open id file " + path);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty() && seen.insert(line).second) ids.push_back(line);
  }
  return ids;
}

}  // namespace grace::client
