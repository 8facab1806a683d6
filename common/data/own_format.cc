#include "common/data/own_format.h"

#include <cmath>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "common/data/csv/csv.h"
#include "common/data/mannersdb.h"
#include "common/data/own_format_rows.h"
#include "common/data/stats.h"

namespace grace::data {

using namespace own_format;  // the column names

namespace {

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

void AppendJsonString(std::string& out, std::string_view s) { out += nlohmann::json(std::string(s)).dump(); }

}  // namespace

StatusOr<core::DatasetKind> ParseDatasetKind(std::string_view name) {
  for (auto k : {core::DatasetKind::kMannersDb, core::DatasetKind::kMannersDbPlus}) {
    if (name == core::DatasetKindName(k)) return k;
  }
  return InvalidArgument("unknown dataset kind '" + std::string(name) + "' (expected manners-db or manners-db-plus)");
}

std::vector<std::string> OwnCsvHeader(core::DatasetKind kind) {
  std::vector<std::string> h = {std::string(kSceneId), std::string(kRobot), std::string(kKind)};
  for (const auto& f : core::SceneFeatures()) h.emplace_back(f.key);
  for (int s = 0; s < core::ActionSlotCount(kind); ++s) h.push_back(SlotName(kind, s));
  for (const auto& c : core::Categories()) h.emplace_back(c.key);
  h.emplace_back(kText);
  h.emplace_back(kAnnotator);
  h.emplace_back(kSynthetic);
  return h;
}

static Status CheckWritable(const Dataset& ds) {
  std::vector<char> has(ds.scenes.size(), 0);
  for (size_t i = 0; i < ds.annotations.size(); ++i) {
    const auto& a = ds.annotations[i];
    if (a.scene_index < 0 || static_cast<size_t>(a.scene_index) >= ds.scenes.size()) {
      return InvalidArgument("annotations[" + std::to_string(i) + "].scene_index " + std::to_string(a.scene_index) +
                             " is out of range");
    }
    if (static_cast<int>(a.scores.size()) != ds.slot_count()) {
      return InvalidArgument("annotations[" + std::to_string(i) + "] has " + std::to_string(a.scores.size()) +
                             " scores, expected " + std::to_string(ds.slot_count()));
    }
    has[a.scene_index] = 1;
  }
  for (size_t s = 0; s < ds.scenes.size(); ++s) {
    if (!has[s]) {
      return FailedPrecondition("scene '" + ds.scenes[s].id +
                                "' has no annotations; the format stores one row per annotation");
    }
  }
  return Status::Ok();
}

std::string DatasetToCsv(const Dataset& ds) {
  std::string out = CsvLine(OwnCsvHeader(ds.kind));
  std::vector<std::string> cells;
  for (const auto& a : ds.annotations) {
    const core::Scene& scene = ds.scenes[a.scene_index];
    cells.clear();
    cells.push_back(scene.id);
    cells.emplace_back(core::RobotName(scene.robot));
    cells.emplace_back(core::DatasetKindName(ds.kind));
    for (double v : scene.features) cells.push_back(FormatDouble(v));
    for (double v : a.scores) cells.push_back(FormatDouble(v));
    for (int c = 0; c < core::kCategoryCount; ++c) cells.push_back(a.explanation ? FormatDouble((*a.explanation)[c]) : "");
    cells.push_back(a.explanation_text);
    cells.push_back(a.annotator_id);
    cells.emplace_back(ds.synthetic ? "true" : "false");
    out += CsvLine(cells);
  }
  return out;
}

std::string DatasetToJsonl(const Dataset& ds) {
  std::string out;
  const int slots = ds.slot_count();
  std::vector<std::string> slot_names;
  for (int s = 0; s < slots; ++s) slot_names.push_back(SlotName(ds.kind, s));
  for (const auto& a : ds.annotations) {
    const core::Scene& scene = ds.scenes[a.scene_index];
    out += "{\"scene_id\":";
    AppendJsonString(out, scene.id);
    out += ",\"robot\":";
    AppendJsonString(out, core::RobotName(scene.robot));
    out += ",\"dataset_kind\":";
    AppendJsonString(out, core::DatasetKindName(ds.kind));
    out += ",\"features\":{";
    for (int f = 0; f < core::kSceneFeatureCount; ++f) {
      if (f) out += ',';
      AppendJsonString(out, core::SceneFeatures()[f].key);
      out += ':' + FormatDouble(scene.features[f]);
    }
    out += "},\"scores\":{";
    for (int s = 0; s < slots; ++s) {
      if (s) out += ',';
      AppendJsonString(out, slot_names[s]);
      out += ':' + FormatDouble(a.scores[s]);
    }
    out += '}';
    if (a.explanation) {
      out += ",\"explanation\":{";
      for (int c = 0; c < core::kCategoryCount; ++c) {
        if (c) out += ',';
        AppendJsonString(out, core::Categories()[c].key);
        out += ':' + FormatDouble((*a.explanation)[c]);
      }
      out += '}';
    }
    if (!a.explanation_text.empty()) {
      out += ",\"explanation_text\":";
      AppendJsonString(out, a.explanation_text);
    }
    out += ",\"annotator_id\":";
    AppendJsonString(out, a.annotator_id);
    out += ds.synthetic ? ",\"synthetic\":true}\n" : ",\"synthetic\":false}\n";
  }
  return out;
}

Status WriteDataset(const Dataset& dataset, const std::string& path) {
  GRACE_RETURN_IF_ERROR(CheckWritable(dataset));
  if (EndsWith(path, ".csv")) return WriteStringToFile(path, DatasetToCsv(dataset));
  if (EndsWith(path, ".jsonl")) return WriteStringToFile(path, DatasetToJsonl(dataset));
  return InvalidArgument("cannot tell the format of '" + path + "': use a .csv or .jsonl extension");
}

StatusOr<FileFormat> DetectFormat(const std::string& path) {
  if (EndsWith(path, ".jsonl")) return FileFormat::kOwnJsonl;
  GRACE_ASSIGN_OR_RETURN(auto text, ReadFileToString(path));
  std::string_view t = text;
  if (t.size() >= 3 && t.substr(0, 3) == "\xEF\xBB\xBF") t.remove_prefix(3);
  const size_t first = t.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && t[first] == '{') return FileFormat::kOwnJsonl;
  // Header only: parse up to the first line break outside quotes by parsing
  // the whole file would be wasteful; the headers of both layouts are one line.
  const size_t eol = t.find('\n');
  GRACE_ASSIGN_OR_RETURN(auto header, ParseCsv(t.substr(0, eol == std::string_view::npos ? t.size() : eol), path));
  if (header.empty()) return InvalidArgument(path + ": empty file");
  if (IsMannersDbHeader(header[0].fields)) return FileFormat::kMannersDbCsv;
  for (const auto& h : header[0].fields) {
    if (h == kSceneId) return FileFormat::kOwnCsv;
  }
  return InvalidArgument(path + ":1: header is neither the MANNERS-DB layout (Stamp + 29 feature columns) nor the "
                         "project's format (scene_id, dataset_kind, ...; see common/data/FORMAT.md)");
}

StatusOr<Dataset> ReadDataset(const std::string& path) {
  GRACE_ASSIGN_OR_RETURN(auto format, DetectFormat(path));
  if (format == FileFormat::kMannersDbCsv) return ReadMannersDbCsv(path);
  GRACE_ASSIGN_OR_RETURN(auto text, ReadFileToString(path));
  if (format == FileFormat::kOwnJsonl) return DatasetFromJsonl(text, path);
  return DatasetFromOwnCsv(text, path);
}

}  // namespace grace::data