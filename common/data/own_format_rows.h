// Internal to common/data: what the own-format readers (own_format_read.cc)
// and writers (own_format.cc) share -- column names, one row as read, and the
// Builder that merges rows into scenes.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/core/status.h"
#include "common/data/csv/csv.h"
#include "common/data/dataset.h"

namespace grace::data::own_format {

inline constexpr std::string_view kSceneId = "scene_id";
inline constexpr std::string_view kRobot = "robot";
inline constexpr std::string_view kKind = "dataset_kind";
inline constexpr std::string_view kText = "explanation_text";
inline constexpr std::string_view kAnnotator = "annotator_id";
inline constexpr std::string_view kSynthetic = "synthetic";

// One annotation row as read, before scenes are merged.
struct Row {
  std::string scene_id;
  core::Robot robot = core::Robot::kUnspecified;
  core::DatasetKind kind = core::DatasetKind::kMannersDb;
  std::array<double, core::kSceneFeatureCount> features{};
  std::vector<double> scores;
  std::optional<core::Labels> explanation;
  std::string text;
  std::string annotator;
  bool synthetic = false;
};

// Merges rows into a Dataset: scenes by scene_id in first-appearance order;
// rows of one scene must agree on robot and features; all rows agree on kind
// and the synthetic flag. `where(field)` names the location for errors.
class Builder {
 public:
  explicit Builder(std::string name) { ds_.source = std::move(name); }

  template <typename Where>
  Status Add(Row row, int line, Where where) {
    if (rows_ == 0) {
      ds_.kind = row.kind;
      ds_.synthetic = row.synthetic;
      first_line_ = line;
    } else {
      if (row.kind != ds_.kind) {
        return InvalidArgument(where(kKind) + ": '" + std::string(core::DatasetKindName(row.kind)) +
                               "' differs from line " + std::to_string(first_line_) + " ('" +
                               std::string(core::DatasetKindName(ds_.kind)) + "'); one kind per file");
      }
      if (row.synthetic != ds_.synthetic) {
        return InvalidArgument(where(kSynthetic) + ": '" + (row.synthetic ? "true" : "false") +
                               "' differs from line " + std::to_string(first_line_) +
                               "; a file is either all synthetic or all collected");
      }
    }
    ++rows_;
    auto [it, inserted] = scene_of_id_.emplace(row.scene_id, static_cast<int>(ds_.scenes.size()));
    if (inserted) {
      core::Scene scene;
      scene.id = row.scene_id;
      scene.robot = row.robot;
      scene.features = row.features;
      ds_.scenes.push_back(std::move(scene));
      scene_line_.push_back(line);
    } else {
      const core::Scene& scene = ds_.scenes[it->second];
      const std::string first = " differs from line " + std::to_string(scene_line_[it->second]) +
                                " of the same scene_id '" + row.scene_id + "'";
      if (scene.robot != row.robot) {
        return InvalidArgument(where(kRobot) + ": '" + std::string(core::RobotName(row.robot)) + "'" + first);
      }
      for (int f = 0; f < core::kSceneFeatureCount; ++f) {
        if (scene.features[f] != row.features[f]) {
          return InvalidArgument(where(core::SceneFeatures()[f].key) + ": '" + FormatDouble(row.features[f]) + "'" +
                                 first + " (" + FormatDouble(scene.features[f]) + ")");
        }
      }
    }
    Annotation a;
    a.scene_index = it->second;
    a.annotator_id = std::move(row.annotator);
    a.scores = std::move(row.scores);
    a.explanation = row.explanation;
    a.explanation_text = std::move(row.text);
    ds_.annotations.push_back(std::move(a));
    return Status::Ok();
  }

  StatusOr<Dataset> Finish();

 private:
  Dataset ds_;
  std::unordered_map<std::string, int> scene_of_id_;
  std::vector<int> scene_line_;
  int rows_ = 0;
  int first_line_ = 0;
};

// INVALID_ARGUMENT "where: 'text' is not a score in 1..5" / "... an encoded
// label in [0, 1]" unless v is one.
Status CheckScore(double v, const std::string& where, const std::string& text);
Status CheckLabel(double v, const std::string& where, const std::string& text);
// true/1/True/TRUE, false/0/False/FALSE or empty (false).
StatusOr<bool> ParseBool(std::string_view s);

}  // namespace grace::data::own_format
