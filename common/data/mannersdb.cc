#include "common/data/mannersdb.h"

#include <unordered_map>

#include "common/core/schema.h"

namespace grace::data {
namespace {

constexpr std::string_view kStampColumn = "Stamp";

bool IsSentinelFeature(int f, double v) {
  const auto kind = core::SceneFeatures()[f].kind;
  if (kind == core::FeatureKind::kDirection) return v == core::kAbsentDirection;
  if (kind == core::FeatureKind::kDistance || kind == core::FeatureKind::kRadius) return v == core::kAbsentDistance;
  return false;
}

}  // namespace

std::string_view MannersDbScoreColumn(int slot) {
  return core::ActionColumn(core::SlotAction(core::DatasetKind::kMannersDb, slot, /*using_circle=*/true));
}

bool IsMannersDbHeader(const std::vector<std::string>& header) {
  auto has = [&](std::string_view name) {
    for (const auto& h : header) {
      if (h == name) return true;
    }
    return false;
  };
  if (!has(kStampColumn)) return false;
  for (const auto& spec : core::SceneFeatures()) {
    if (!has(spec.column)) return false;
  }
  return true;
}

StatusOr<Dataset> MannersDbFromTable(const CsvTable& table) {
  constexpr int kSlots = 8;
  GRACE_ASSIGN_OR_RETURN(auto stamp_col, table.RequireColumn(kStampColumn));
  std::array<int, core::kSceneFeatureCount> feature_cols{};
  for (int f = 0; f < core::kSceneFeatureCount; ++f) {
    GRACE_ASSIGN_OR_RETURN(auto c, table.RequireColumn(core::SceneFeatures()[f].column));
    feature_cols[f] = c;
  }
  std::array<int, kSlots> score_cols{};
  for (int s = 0; s < kSlots; ++s) {
    GRACE_ASSIGN_OR_RETURN(auto c, table.RequireColumn(MannersDbScoreColumn(s)));
    score_cols[s] = c;
  }

  Dataset ds;
  ds.kind = core::DatasetKind::kMannersDb;
  ds.source = table.name;
  std::unordered_map<std::string, int> scene_of_stamp;
  std::vector<const CsvRecord*> first_row;  // per scene, for consistency messages
  bool all_unit_range = !table.rows.empty();
  bool any_sentinel = false;

  for (const CsvRecord& row : table.rows) {
    const std::string& stamp = row.fields[stamp_col];
    if (stamp.empty()) return table.CellError(row, stamp_col, "is empty, expected a scene id");
    std::array<double, core::kSceneFeatureCount> features{};
    for (int f = 0; f < core::kSceneFeatureCount; ++f) {
      GRACE_ASSIGN_OR_RETURN(auto v, table.Number(row, feature_cols[f]));
      features[f] = v;
      if (v < 0.0 || v > 1.0) all_unit_range = false;
      if (IsSentinelFeature(f, v)) any_sentinel = true;
    }
    Annotation ann;
    ann.scores.resize(kSlots);
    for (int s = 0; s < kSlots; ++s) {
      GRACE_ASSIGN_OR_RETURN(auto v, table.Number(row, score_cols[s]));
      if (v < 1.0 || v > 5.0) return table.CellError(row, score_cols[s], "is not a score in 1..5");
      ann.scores[s] = v;
    }
    auto [it, inserted] = scene_of_stamp.emplace(stamp, static_cast<int>(ds.scenes.size()));
    if (inserted) {
      core::Scene scene;
      scene.id = stamp;
      scene.features = features;
      ds.scenes.push_back(std::move(scene));
      first_row.push_back(&row);
    } else {
      const core::Scene& scene = ds.scenes[it->second];
      for (int f = 0; f < core::kSceneFeatureCount; ++f) {
        if (scene.features[f] != features[f]) {
          return table.CellError(row, feature_cols[f],
                                 "differs from line " + std::to_string(first_row[it->second]->line) +
                                     " of the same Stamp '" + stamp + "' (" + FormatDouble(scene.features[f]) + ")");
        }
      }
    }
    ann.scene_index = it->second;
    ds.annotations.push_back(std::move(ann));
  }

  ds.normalized = all_unit_range && !any_sentinel;
  if (!ds.normalized) {
    for (size_t i = 0; i < ds.scenes.size(); ++i) {
      Status st = core::ValidateScene(ds.scenes[i], "Stamp " + ds.scenes[i].id);
      if (!st.ok()) {
        // Name the offending column: the first feature that fails on its own
        // in an otherwise valid scene; else it is the circle/arrow pairing.
        int bad_col = feature_cols[core::kUsingCircleIndex];
        for (int f = 0; f < core::kSceneFeatureCount; ++f) {
          core::Scene probe;
          probe.features[core::kUsingCircleIndex] = 1.0;
          if (f == core::kUsingCircleIndex || f == core::kUsingArrowIndex) continue;
          probe.features[f] = ds.scenes[i].features[f];
          if (!core::ValidateScene(probe).ok()) {
            bad_col = feature_cols[f];
            break;
          }
        }
        return table.CellError(*first_row[i], bad_col, "is not valid: " + st.message());
      }
    }
  }
  return ds;
}

StatusOr<Dataset> ReadMannersDbCsv(const std::string& path) {
  GRACE_ASSIGN_OR_RETURN(auto table, ReadCsvFile(path));
  return MannersDbFromTable(table);
}

}  // namespace grace::data
