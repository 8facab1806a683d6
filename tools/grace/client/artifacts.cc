#include "tools/grace/client/artifacts.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/data/own_format.h"
#include "common/data/twin.h"
#include "tools/grace/client/process.h"

namespace grace::client {
namespace fs = std::filesystem;

#ifndef GRACE_DEFAULT_MANNERSDB_DIR
#define GRACE_DEFAULT_MANNERSDB_DIR "../shared/data/mannersdb"
#endif

std::string DefaultMannersDbDir() {
  if (const char* env = std::getenv("GRACE_MANNERSDB_DIR"); env && *env) return env;
  return GRACE_DEFAULT_MANNERSDB_DIR;
}

std::string SelfExecutable() {
  std::error_code ec;
  auto p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "grace" : p.string();
}

std::string KindDescription(core::DatasetKind kind) {
  return kind == core::DatasetKind::kMannersDb ? "MANNERS-DB (8 actions)" : "MANNERS-DB+ (9 actions)";
}

namespace {

DataChoice RealData(const fs::path& dir) {
  DataChoice d;
  d.annotations = (dir / "not_normallized.csv").string();
  d.real = true;
  d.kind = core::DatasetKind::kMannersDb;
  d.has_explanations = false;
  d.description = "real MANNERS-DB (" + d.annotations + ")";
  std::error_code ec;
  if (fs::exists(dir / "manners_db_t5_results.csv", ec)) d.llm_results = (dir / "manners_db_t5_results.csv").string();
  return d;
}

StatusOr<DataChoice> Twin(const fs::path& dir, const std::string& grace_binary, const std::string& work_dir) {
  std::error_code ec;
  DataChoice d;
  d.twin_dir = dir.string();
  d.annotations = (dir / "annotations.csv").string();
  d.kind = core::DatasetKind::kMannersDbPlus;
  d.has_explanations = true;
  const bool real_present = fs::exists(fs::path(DefaultMannersDbDir()) / "not_normallized.csv", ec);
  d.description = "the synthetic MANNERS-DB+ twin (" + d.twin_dir +
                  (real_present ? ")" : "; real MANNERS-DB not found at " + DefaultMannersDbDir() + ")");
  if (!fs::exists(d.annotations, ec)) {
    std::vector<std::string> argv{grace_binary, "data", "synth", "--seed", "1", "--out", d.twin_dir};
    // The twin resamples real MANNERS-DB scenes; without them its scenes
    // come from the generator.
    if (!real_present) argv.push_back("--generate");
    spdlog::info("generating the MANNERS-DB+ twin into {} (grace data synth --seed 1{})", d.twin_dir,
                 argv.back() == "--generate" ? " --generate" : "");
    const std::string log = (fs::path(work_dir) / "data-synth.log").string();
    GRACE_ASSIGN_OR_RETURN(const int rc, RunCommand(argv, log));
    if (rc != 0) return Internal("grace data synth failed (exit " + std::to_string(rc) + "); " + log + ":\n" + TailOfFile(log));
  }
  return d;
}

// A user's own file: what it holds decides the kind the stack serves.
StatusOr<DataChoice> OwnData(const fs::path& file, std::string description) {
  auto ds = data::ReadDataset(file.string());
  if (!ds.ok()) return ds.status().WithContext("--data");
  DataChoice d;
  d.annotations = file.string();
  d.kind = ds->kind;
  d.has_explanations = false;
  for (const auto& a : ds->annotations) {
    if (a.explanation) {
      d.has_explanations = true;
      break;
    }
  }
  d.description = std::move(description) + (ds->synthetic ? " [SYNTHETIC]" : "");
  return d;
}

Status RunTraining(const TrainPlan& plan, const std::string& what, const std::string& trained_on,
                   const std::vector<std::string>& argv, const std::string& out_path) {
  std::error_code ec;
  const std::string log = (fs::path(plan.work_dir) / ("train-" + what + ".log")).string();
  spdlog::info("training the {} on {} -> {} (log {})", what, trained_on, out_path, log);
  GRACE_ASSIGN_OR_RETURN(const int rc, RunCommand(argv, log));
  if (rc != 0 || !fs::exists(out_path, ec)) {
    return Internal("training the " + what + " failed (exit " + std::to_string(rc) + "); " + log + ":\n" +
                    TailOfFile(log));
  }
  return Status::Ok();
}

// Ok(true): out_path exists and fits the stack; Ok(false): train it.
StatusOr<bool> KeepExisting(const TrainPlan& plan, const std::string& what, const std::string& out_path) {
  std::error_code ec;
  if (!fs::exists(out_path, ec)) return false;
  auto info = ReadArtifactInfo(out_path);
  if (info.ok() && info->kind == plan.data.kind) {
    spdlog::info("{} artifact {} exists ({}), not retraining", what, out_path, info->ToString());
    return true;
  }
  const std::string why = info.ok() ? "was trained for " + KindDescription(info->kind) + " scenes"
                                    : "is not readable (" + info.status().message() + ")";
  if (!plan.replace_mismatched) {
    return FailedPrecondition("the " + what + " artifact " + out_path + " " + why + " but the stack serves " +
                              KindDescription(plan.data.kind) + " scenes (" + plan.data.description +
                              "); give an artifact trained for them, or leave the flag out to train one");
  }
  spdlog::warn("{} artifact {} {} but the stack serves {} scenes: retraining it", what, out_path, why,
               KindDescription(plan.data.kind));
  return false;
}

}  // namespace

std::string ArtifactInfo::ToString() const {
  return model_id + ", " + KindDescription(kind) + ", trained on " + (trained_on.empty() ? "?" : trained_on) +
         (synthetic ? " [SYNTHETIC]" : "");
}

StatusOr<ArtifactInfo> ReadArtifactInfo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("artifact '" + path + "' not found or unreadable");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return DataLoss("artifact '" + path + "' is not JSON");
  auto text = [](const nlohmann::json& o, const char* key) {
    auto it = o.find(key);
    return it != o.end() && it->is_string() ? it->get<std::string>() : std::string();
  };
  auto flag = [](const nlohmann::json& o, const char* key) {
    auto it = o.find(key);
    return it != o.end() && it->is_boolean() && it->get<bool>();
  };
  ArtifactInfo info;
  info.model_id = text(j, "model_id");
  std::string kind = text(j, "dataset_kind");  // autoencoder artifacts
  if (!kind.empty()) {
    info.synthetic = flag(j, "synthetic");
    if (auto t = j.find("training"); t != j.end() && t->is_object()) info.trained_on = text(*t, "data");
  } else if (auto ds = j.find("dataset"); ds != j.end() && ds->is_object()) {  // gate artifacts
    kind = text(*ds, "kind");
    info.trained_on = text(*ds, "source");
    info.synthetic = flag(*ds, "synthetic");
  }
  if (kind.empty()) return DataLoss("artifact '" + path + "' records no dataset kind");
  auto parsed = data::ParseDatasetKind(kind);
  if (!parsed.ok()) return parsed.status().WithContext("artifact '" + path + "'");
  info.kind = *parsed;
  return info;
}

Status WriteMannersDbView(const std::string& plus_annotations, const std::string& out_path) {
  GRACE_ASSIGN_OR_RETURN(const auto plus, data::ReadDataset(plus_annotations));
  if (plus.kind != core::DatasetKind::kMannersDbPlus) {
    return InvalidArgument(plus_annotations + " is " + std::string(core::DatasetKindName(plus.kind)) +
                           " data, not MANNERS-DB+");
  }
  // Written beside and renamed, so a crash never leaves half a file that a
  // later run would take as done.
  const std::string tmp = out_path + ".tmp" + fs::path(out_path).extension().string();
  GRACE_RETURN_IF_ERROR(data::WriteDataset(data::MannersDbView(plus), tmp));
  std::error_code ec;
  fs::rename(tmp, out_path, ec);
  if (ec) return Unavailable("cannot rename " + tmp + " to " + out_path + ": " + ec.message());
  return Status::Ok();
}

StatusOr<DataChoice> ChooseData(const std::string& flag, const std::string& work_dir, const std::string& grace_binary) {
  std::error_code ec;
  if (flag.empty() || flag == "real") {
    const fs::path real = DefaultMannersDbDir();
    if (fs::exists(real / "not_normallized.csv", ec)) return RealData(real);
    if (flag == "real") {
      return NotFound("--data real: real MANNERS-DB not found at " + real.string() +
                      " (no not_normallized.csv); set GRACE_MANNERSDB_DIR or give --data DIR");
    }
    return Twin(fs::path(work_dir) / "twin", grace_binary, work_dir);
  }
  if (flag == "twin") return Twin(fs::path(work_dir) / "twin", grace_binary, work_dir);
  const fs::path p = flag;
  if (fs::is_directory(p, ec)) {
    if (fs::exists(p / "not_normallized.csv", ec)) return RealData(p);
    if (fs::exists(p / "annotations.csv", ec)) {
      auto d = OwnData(p / "annotations.csv", "the dataset in " + p.string());
      if (d.ok()) d->twin_dir = p.string();
      return d;
    }
    return NotFound("--data " + flag + " has neither not_normallized.csv nor annotations.csv");
  }
  if (!fs::exists(p, ec)) return NotFound("--data " + flag + " does not exist");
  if (p.filename() == "not_normallized.csv") {
    DataChoice d = RealData(p.parent_path());
    d.annotations = p.string();
    d.description = "real MANNERS-DB (" + p.string() + ")";
    return d;
  }
  return OwnData(p, "the dataset (" + p.string() + ")");
}

Status EnsureGateArtifact(const TrainPlan& plan, const std::string& out_path) {
  GRACE_ASSIGN_OR_RETURN(const bool keep, KeepExisting(plan, "gate", out_path));
  if (keep) return Status::Ok();
  std::vector<std::string> argv{plan.grace_binary, "train", "gate", "--data", plan.data.annotations,
                                "--model", "svm", "--out", out_path};
  argv.insert(argv.end(), plan.gate_extra.begin(), plan.gate_extra.end());
  return RunTraining(plan, "gate", plan.data.description, argv, out_path);
}

Status EnsureAutoencoderArtifact(const TrainPlan& plan, const std::string& out_path) {
  GRACE_ASSIGN_OR_RETURN(const bool keep, KeepExisting(plan, "autoencoder", out_path));
  if (keep) return Status::Ok();
  std::string annotations = plan.data.annotations;
  std::string trained_on = plan.data.description;
  if (!plan.data.has_explanations) {
    // GRACE learns from explanations and this data has none (real
    // MANNERS-DB): train on the synthetic twin, viewed as this kind.
    GRACE_ASSIGN_OR_RETURN(const DataChoice twin,
                           Twin(fs::path(plan.work_dir) / "twin", plan.grace_binary, plan.work_dir));
    annotations = twin.annotations;
    trained_on = "the SYNTHETIC MANNERS-DB+ twin (" + twin.twin_dir + ")";
    if (plan.data.kind == core::DatasetKind::kMannersDb) {
      annotations = (fs::path(twin.twin_dir) / "annotations.manners-db-view.csv").string();
      std::error_code ec, ec2;
      // Rewritten when the twin is newer (regenerated) than its view.
      if (!fs::exists(annotations, ec) ||
          fs::last_write_time(annotations, ec) < fs::last_write_time(twin.annotations, ec2)) {
        GRACE_RETURN_IF_ERROR(WriteMannersDbView(twin.annotations, annotations));
      }
      trained_on = "the SYNTHETIC twin's MANNERS-DB view (" + annotations +
                   "; 8 actions, slot 8 = cleaning in circle scenes, starting_conversation in arrow scenes)";
    }
    spdlog::warn("{} has no explanations: training the autoencoder on {}", plan.data.description, trained_on);
  }
  std::vector<std::string> argv{plan.grace_binary, "train", "autoencoder", "--data", annotations};
  argv.insert(argv.end(), {"--llm", plan.sim_preset});
  argv.insert(argv.end(), {"--out", out_path});
  argv.insert(argv.end(), plan.ae_extra.begin(), plan.ae_extra.end());
  return RunTraining(plan, "autoencoder", trained_on, argv, out_path);
}

}  // namespace grace::client
