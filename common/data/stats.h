// Descriptive statistics of a dataset: per-scene score means and variances
// (the weak-label input V_x of docs/METHOD.md 1.1) and a summary for
// `grace data inspect` and the twin's calibration.
#pragma once

#include <string>
#include <vector>

#include "common/data/dataset.h"

namespace grace::data {

// [scene][slot]: sample variance (ddof = 1) of the scene's scores for that
// slot. A scene with a single annotation (or none) gets variance 0 in every
// slot: one opinion shows no disagreement, and 0 keeps such scenes in the
// "certain" cluster rather than dropping them.
std::vector<std::vector<double>> PerSceneActionVariance(const Dataset& dataset);

// [scene][slot]: mean score. A scene without annotations gets NaN (never
// happens for files read by common/data, where scenes come from rows).
std::vector<std::vector<double>> PerSceneMeanScores(const Dataset& dataset);

// Annotations per scene.
std::vector<int> AnnotationsPerScene(const Dataset& dataset);

struct DatasetSummary {
  core::DatasetKind kind = core::DatasetKind::kMannersDb;
  bool normalized = false;
  bool synthetic = false;
  int scenes = 0;
  int annotations = 0;
  double annotators_per_scene_mean = 0;
  int annotators_per_scene_min = 0;
  int annotators_per_scene_max = 0;
  int robots_present = 0;                // distinct robots among scenes (0 = none set)
  std::vector<double> action_mean;       // per slot, over annotations
  std::vector<double> action_std;        // per slot, sample std (ddof = 1) over annotations
  std::vector<double> action_variance;   // per slot, mean over scenes of the per-scene variance
  double mean_action_variance = 0;       // mean of action_variance
  std::vector<std::string> slot_names;   // action key per slot ("cleaning_or_starting_conversation" for MANNERS-DB slot 8)
};

DatasetSummary Summarize(const Dataset& dataset);

// Name of a score slot in files and summaries: the action key, except
// MANNERS-DB's slot 8 which is "cleaning_or_starting_conversation".
std::string SlotName(core::DatasetKind kind, int slot);

}  // namespace grace::data
