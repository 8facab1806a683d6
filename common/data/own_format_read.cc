// Readers of the project's own dataset format (FORMAT.md): CSV and JSONL,
// one row per annotation, merged into scenes by own_format::Builder.
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "common/data/own_format.h"
#include "common/data/own_format_rows.h"
#include "common/data/stats.h"

namespace grace::data {

using namespace own_format;  // the column names, Row and Builder

StatusOr<Dataset> DatasetFromOwnCsv(std::string_view text, const std::string& name) {
  GRACE_ASSIGN_OR_RETURN(const CsvTable t, CsvTableFromText(text, name));
  GRACE_ASSIGN_OR_RETURN(auto id_col, t.RequireColumn(kSceneId));
  GRACE_ASSIGN_OR_RETURN(auto kind_col, t.RequireColumn(kKind));
  const auto robot_col = t.Column(kRobot);
  const auto text_col = t.Column(kText);
  const auto annotator_col = t.Column(kAnnotator);
  const auto synthetic_col = t.Column(kSynthetic);
  std::array<int, core::kSceneFeatureCount> feature_cols{};
  for (int f = 0; f < core::kSceneFeatureCount; ++f) {
    GRACE_ASSIGN_OR_RETURN(auto c, t.RequireColumn(core::SceneFeatures()[f].key));
    feature_cols[f] = c;
  }
  // Explanation columns: all seven or none.
  std::array<std::optional<int>, core::kCategoryCount> label_cols{};
  int label_present = 0;
  for (int c = 0; c < core::kCategoryCount; ++c) {
    label_cols[c] = t.Column(core::Categories()[c].key);
    label_present += label_cols[c].has_value();
  }
  if (label_present != 0 && label_present != core::kCategoryCount) {
    for (int c = 0; c < core::kCategoryCount; ++c) {
      if (!label_cols[c]) {
        return InvalidArgument(name + ":1: missing column '" + std::string(core::Categories()[c].key) +
                               "' (explanation columns come as all seven or none)");
      }
    }
  }
  if (t.rows.empty()) return InvalidArgument(name + ": no annotation rows");
  auto kind_or = ParseDatasetKind(t.rows[0].fields[kind_col]);
  if (!kind_or.ok()) return t.CellError(t.rows[0], kind_col, "is not a dataset kind (manners-db, manners-db-plus)");
  const core::DatasetKind kind = *kind_or;
  std::vector<int> score_cols;
  for (int s = 0; s < core::ActionSlotCount(kind); ++s) {
    GRACE_ASSIGN_OR_RETURN(auto c, t.RequireColumn(SlotName(kind, s)));
    score_cols.push_back(c);
  }

  Builder builder(name);
  for (const CsvRecord& rec : t.rows) {
    Row row;
    row.scene_id = rec.fields[id_col];
    if (row.scene_id.empty()) return t.CellError(rec, id_col, "is empty, expected a scene id");
    auto k = ParseDatasetKind(rec.fields[kind_col]);
    if (!k.ok()) return t.CellError(rec, kind_col, "is not a dataset kind (manners-db, manners-db-plus)");
    row.kind = *k;
    if (robot_col) {
      auto r = core::ParseRobot(rec.fields[*robot_col]);
      if (!r.ok()) return t.CellError(rec, *robot_col, "is not a robot (pepper, nao, pr2 or empty)");
      row.robot = *r;
    }
    for (int f = 0; f < core::kSceneFeatureCount; ++f) {
      GRACE_ASSIGN_OR_RETURN(auto v, t.Number(rec, feature_cols[f]));
      row.features[f] = v;
    }
    for (int col : score_cols) {
      GRACE_ASSIGN_OR_RETURN(auto v, t.Number(rec, col));
      GRACE_RETURN_IF_ERROR(CheckScore(v, t.Where(rec, col), rec.fields[col]));
      row.scores.push_back(v);
    }
    if (label_present) {
      int empty = 0;
      for (int c = 0; c < core::kCategoryCount; ++c) empty += rec.fields[*label_cols[c]].empty();
      if (empty != 0 && empty != core::kCategoryCount) {
        for (int c = 0; c < core::kCategoryCount; ++c) {
          if (rec.fields[*label_cols[c]].empty()) {
            return t.CellError(rec, *label_cols[c], "is empty while other explanation labels are set");
          }
        }
      }
      if (empty == 0) {
        core::Labels labels{};
        for (int c = 0; c < core::kCategoryCount; ++c) {
          GRACE_ASSIGN_OR_RETURN(auto v, t.Number(rec, *label_cols[c]));
          GRACE_RETURN_IF_ERROR(CheckLabel(v, t.Where(rec, *label_cols[c]), rec.fields[*label_cols[c]]));
          labels[c] = v;
        }
        row.explanation = labels;
      }
    }
    if (text_col) row.text = rec.fields[*text_col];
    if (annotator_col) row.annotator = rec.fields[*annotator_col];
    if (synthetic_col) {
      auto b = ParseBool(rec.fields[*synthetic_col]);
      if (!b.ok()) return t.CellError(rec, *synthetic_col, "is not true or false");
      row.synthetic = *b;
    }
    const int line = rec.line;
    GRACE_RETURN_IF_ERROR(builder.Add(std::move(row), line, [&](std::string_view column) {
      const auto c = t.Column(column);
      return c ? t.Where(rec, *c) : name + ":" + std::to_string(line) + ": " + std::string(column);
    }));
  }
  return builder.Finish();
}

StatusOr<Dataset> DatasetFromJsonl(std::string_view text, const std::string& name) {
  using nlohmann::json;
  Builder builder(name);
  size_t pos = 0;
  int line = 0;
  while (pos < text.size()) {
    ++line;
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    const std::string at = name + ":" + std::to_string(line);
    if (raw.empty()) {
      if (pos >= text.size()) break;  // final line break
      return InvalidArgument(at + ": blank line, expected a JSON object");
    }
    json j;
    try {
      j = json::parse(raw);
    } catch (const json::parse_error& e) {
      return InvalidArgument(at + ": column " + std::to_string(e.byte) + ": not valid JSON (" + e.what() + ")");
    } catch (const json::exception& e) {
      // A number too large for a double (1e999) is out_of_range, not a
      // parse_error; uncaught, it ended the process (found by fuzz_own_jsonl).
      return InvalidArgument(at + ": not valid JSON (" + e.what() + ")");
    }
    if (!j.is_object()) return InvalidArgument(at + ": expected a JSON object");
    auto field = [&](std::string_view key) { return at + ": field '" + std::string(key) + "'"; };
    auto get_string = [&](std::string_view key, bool required, std::string* out) -> Status {
      auto it = j.find(std::string(key));
      if (it == j.end() || it->is_null()) {
        return required ? InvalidArgument(field(key) + " is missing") : Status::Ok();
      }
      if (!it->is_string()) return InvalidArgument(field(key) + ": " + it->dump() + " is not a string");
      *out = it->get<std::string>();
      return Status::Ok();
    };
    auto number = [&](const json& v, const std::string& where) -> StatusOr<double> {
      if (!v.is_number()) return InvalidArgument(where + ": " + v.dump() + " is not a number");
      const double d = v.get<double>();
      if (!std::isfinite(d)) return InvalidArgument(where + ": " + v.dump() + " is not a finite number");
      return d;
    };
    static const std::vector<std::string> kKnown = {"scene_id", "robot", "dataset_kind", "features", "scores",
                                                    "explanation", "explanation_text", "annotator_id", "synthetic"};
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (std::find(kKnown.begin(), kKnown.end(), it.key()) == kKnown.end()) {
        return InvalidArgument(field(it.key()) + " is not part of the format (FORMAT.md)");
      }
    }
    Row row;
    GRACE_RETURN_IF_ERROR(get_string(kSceneId, true, &row.scene_id));
    if (row.scene_id.empty()) return InvalidArgument(field(kSceneId) + " is empty");
    std::string s;
    GRACE_RETURN_IF_ERROR(get_string(kRobot, false, &s));
    auto robot = core::ParseRobot(s);
    if (!robot.ok()) return InvalidArgument(field(kRobot) + ": '" + s + "' is not a robot (pepper, nao, pr2 or empty)");
    row.robot = *robot;
    s.clear();
    GRACE_RETURN_IF_ERROR(get_string(kKind, true, &s));
    auto kind = ParseDatasetKind(s);
    if (!kind.ok()) return InvalidArgument(field(kKind) + ": " + kind.status().message());
    row.kind = *kind;
    // features: object with all 29 keys.
    auto fit = j.find("features");
    if (fit == j.end() || !fit->is_object()) return InvalidArgument(field("features") + " is missing or not an object");
    for (auto it = fit->begin(); it != fit->end(); ++it) {
      if (!core::FeatureIndex(it.key())) return InvalidArgument(field("features." + it.key()) + " is not a feature key");
    }
    for (int f = 0; f < core::kSceneFeatureCount; ++f) {
      const std::string key(core::SceneFeatures()[f].key);
      auto v = fit->find(key);
      if (v == fit->end()) return InvalidArgument(field("features." + key) + " is missing");
      GRACE_ASSIGN_OR_RETURN(auto d, number(*v, field("features." + key)));
      row.features[f] = d;
    }
    auto sit = j.find("scores");
    if (sit == j.end() || !sit->is_object()) return InvalidArgument(field("scores") + " is missing or not an object");
    const int slots = core::ActionSlotCount(row.kind);
    if (static_cast<int>(sit->size()) != slots) {
      return InvalidArgument(field("scores") + " has " + std::to_string(sit->size()) + " entries, expected " +
                             std::to_string(slots) + " for " + std::string(core::DatasetKindName(row.kind)));
    }
    for (int k = 0; k < slots; ++k) {
      const std::string key = SlotName(row.kind, k);
      auto v = sit->find(key);
      if (v == sit->end()) return InvalidArgument(field("scores." + key) + " is missing");
      GRACE_ASSIGN_OR_RETURN(auto d, number(*v, field("scores." + key)));
      GRACE_RETURN_IF_ERROR(CheckScore(d, field("scores." + key), v->dump()));
      row.scores.push_back(d);
    }
    auto eit = j.find("explanation");
    if (eit != j.end() && !eit->is_null()) {
      if (!eit->is_object()) return InvalidArgument(field("explanation") + " is not an object");
      if (eit->size() != static_cast<size_t>(core::kCategoryCount)) {
        return InvalidArgument(field("explanation") + " has " + std::to_string(eit->size()) +
                               " entries, expected all 7 categories");
      }
      core::Labels labels{};
      for (int c = 0; c < core::kCategoryCount; ++c) {
        const std::string key(core::Categories()[c].key);
        auto v = eit->find(key);
        if (v == eit->end()) return InvalidArgument(field("explanation." + key) + " is missing");
        GRACE_ASSIGN_OR_RETURN(auto d, number(*v, field("explanation." + key)));
        GRACE_RETURN_IF_ERROR(CheckLabel(d, field("explanation." + key), v->dump()));
        labels[c] = d;
      }
      row.explanation = labels;
    }
    GRACE_RETURN_IF_ERROR(get_string(kText, false, &row.text));
    GRACE_RETURN_IF_ERROR(get_string(kAnnotator, false, &row.annotator));
    auto yit = j.find("synthetic");
    if (yit != j.end() && !yit->is_null()) {
      if (!yit->is_boolean()) return InvalidArgument(field(kSynthetic) + ": " + yit->dump() + " is not true or false");
      row.synthetic = yit->get<bool>();
    }
    GRACE_RETURN_IF_ERROR(builder.Add(std::move(row), line, [&](std::string_view key) {
      const bool is_feature = core::FeatureIndex(key).has_value() && key != kRobot;
      return field(is_feature ? "features." + std::string(key) : std::string(key));
    }));
  }
  return builder.Finish();
}

}  // namespace grace::data
