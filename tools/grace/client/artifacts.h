// Picks the data a local stack is trained on and trains the gate and
// autoencoder artifacts that are missing, by running `grace data synth` and
// `grace train ...` (the same commands a user would run).
//
// One stack serves one kind of scene: real MANNERS-DB (8 action slots, no
// robot) or MANNERS-DB+ (9 slots, a robot). Both artifacts are trained for
// that kind. Real MANNERS-DB has no explanations, so its autoencoder is
// trained on the synthetic twin's MANNERS-DB view (the twin's scores mapped
// onto MANNERS-DB's 8 slots; slot 8 = cleaning in circle scenes, starting a
// conversation in arrow scenes) and says so in its artifact.
#pragma once

#include <string>
#include <vector>

#include "common/core/schema.h"
#include "common/core/status.h"

namespace grace::client {

struct DataChoice {
  std::string annotations;  // the annotation file to train on
  bool real = false;        // real MANNERS-DB (else the synthetic twin)
  std::string description;  // "real MANNERS-DB (/path/not_normallized.csv)" / "the synthetic MANNERS-DB+ twin ..."
  // The scenes the stack serves (and both artifacts are trained for).
  core::DatasetKind kind = core::DatasetKind::kMannersDbPlus;
  // Whether the annotations carry explanations (the autoencoder learns from
  // them; without, it is trained on the twin's view of this kind).
  bool has_explanations = true;
  // Real data: the flan-t5 answer probabilities for the 100 test scenes
  // (manners_db_t5_results.csv), for the replay backend and `train ae`.
  std::string llm_results;
  std::string twin_dir;  // twin: the `grace data synth` output directory
};

// The real MANNERS-DB directory when present: $GRACE_MANNERSDB_DIR, else the
// one configured at build time (../shared/data/mannersdb beside the repo).
std::string DefaultMannersDbDir();

// data_flag: a file (annotations CSV/JSONL), a directory holding
// not_normallized.csv or annotations.csv, "real" (real MANNERS-DB; an error
// when it is not there), "twin", or "" (real MANNERS-DB when present, else a
// twin generated into work_dir/twin with seed 1).
StatusOr<DataChoice> ChooseData(const std::string& data_flag, const std::string& work_dir,
                                const std::string& grace_binary);

struct TrainPlan {
  std::string grace_binary;  // this `grace`
  std::string work_dir;      // logs (and the twin, when one is needed) go here
  DataChoice data;
  std::string sim_preset = "flan-t5-xxl";  // the twin's simulated LLM for `train ae`
  std::vector<std::string> gate_extra;     // extra flags for `grace train gate`
  std::vector<std::string> ae_extra;       // extra flags for `grace train ae`
  // An existing artifact trained for the other kind of scene is retrained
  // (true: the artifact is the stack's own default file) or refused with
  // FAILED_PRECONDITION (false: the user named it).
  bool replace_mismatched = true;
};

// Trains out_path unless it exists and fits plan.data.kind. Logs to
// work_dir/train-<what>.log; a failure quotes the end of the log.
Status EnsureGateArtifact(const TrainPlan& plan, const std::string& out_path);
Status EnsureAutoencoderArtifact(const TrainPlan& plan, const std::string& out_path);

// What a gate or autoencoder artifact says about itself.
struct ArtifactInfo {
  core::DatasetKind kind = core::DatasetKind::kMannersDbPlus;  // the scenes it serves
  std::string model_id;
  std::string trained_on;  // the training data's source
  bool synthetic = false;  // trained on synthetic data (the twin)
  // "svm-1a2b3c4d, MANNERS-DB (8 actions), trained on PATH [SYNTHETIC]"
  std::string ToString() const;
};
StatusOr<ArtifactInfo> ReadArtifactInfo(const std::string& path);

// Writes the MANNERS-DB view of a MANNERS-DB+ annotation file (8 slots,
// explanations kept, still marked synthetic) to out_path (.csv or .jsonl).
Status WriteMannersDbView(const std::string& plus_annotations, const std::string& out_path);

// "MANNERS-DB (8 actions)" / "MANNERS-DB+ (9 actions)".
std::string KindDescription(core::DatasetKind kind);

// Path of the running executable (/proc/self/exe).
std::string SelfExecutable();

}  // namespace grace::client
