#include "common/data/own_format_rows.h"

#include <cmath>

namespace grace::data::own_format {

StatusOr<Dataset> Builder::Finish() {
  if (rows_ == 0) return InvalidArgument(ds_.source + ": no annotation rows");
  bool unit = true, sentinel = false;
  for (const auto& s : ds_.scenes) {
    for (int f = 0; f < core::kSceneFeatureCount; ++f) {
      const double v = s.features[f];
      if (v < 0 || v > 1) unit = false;
      if (v == core::kAbsentDistance || v == core::kAbsentDirection) sentinel = true;
    }
  }
  ds_.normalized = unit && !sentinel;
  if (!ds_.normalized) {
    for (size_t i = 0; i < ds_.scenes.size(); ++i) {
      Status st = core::ValidateScene(ds_.scenes[i], "scene_id " + ds_.scenes[i].id);
      if (!st.ok()) return InvalidArgument(ds_.source + ":" + std::to_string(scene_line_[i]) + ": " + st.message());
    }
  }
  return std::move(ds_);
}

Status CheckScore(double v, const std::string& where, const std::string& text) {
  if (!std::isfinite(v) || v < 1.0 || v > 5.0) return InvalidArgument(where + ": '" + text + "' is not a score in 1..5");
  return Status::Ok();
}
Status CheckLabel(double v, const std::string& where, const std::string& text) {
  if (!std::isfinite(v) || v < 0.0 || v > 1.0) {
    return InvalidArgument(where + ": '" + text + "' is not an encoded label in [0, 1]");
  }
  return Status::Ok();
}

StatusOr<bool> ParseBool(std::string_view s) {
  if (s == "true" || s == "1" || s == "True" || s == "TRUE") return true;
  if (s == "false" || s == "0" || s == "False" || s == "FALSE" || s.empty()) return false;
  return InvalidArgument("not a boolean");
}

}  // namespace grace::data::own_format
