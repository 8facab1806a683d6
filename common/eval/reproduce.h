// `grace reproduce`: every published figure of the GRACE paper that the
// project can compute, beside the project's number, on real MANNERS-DB and
// on the SYNTHETIC MANNERS-DB+ twin, plus the twin's calibration checks, the
// sensitivity of GRACE's gain to how informative explanations are, and
// Fig. 3. The report (Markdown, HTML, JSON for the plots) is written by
// tools/grace/cmd_reproduce.cc.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/data/calibration.h"

namespace grace::eval {

struct ReproduceOptions {
  std::string mannersdb_dir;  // holds not_normallized.csv and the two result files
  bool quick = false;         // small twin, few candidates and epochs (the ctest)
  int threads = 2;
  uint64_t seed = 1;          // the twin's seed (folds use seed 0 as the eval commands do)
  // Twin size and training budget; 0 = the mode's default (see reproduce.cc).
  int scenes_per_robot = 0;
  int max_epochs = 0;
  int gate_candidates = 0;
  std::function<void(const std::string&)> progress;  // one line per step (stderr)
};

// One published number beside the project's.
struct Comparison {
  std::string section;  // "Table I, MANNERS-DB+"
  std::string item;     // "LR balanced accuracy"
  double paper = 0;
  double ours = 0;      // NaN when not computed
  std::string kind;     // "real", "fitted" or "prediction" (twin)
  std::string note;
};

struct SensitivityPoint {
  double explained_share = 0;
  double ae_rmse = 0, grace_rmse = 0;
  double gain() const { return ae_rmse - grace_rmse; }
};

struct ReproduceResult {
  std::vector<Comparison> rows;
  data::TwinCalibration calibration;
  std::vector<SensitivityPoint> sensitivity;
  double default_explained_share = 0;
  double share_for_paper_gain = -1;  // smallest share whose gain reaches kGraceGainLow; -1 if none
  std::string conclusion;
  nlohmann::json figures;             // the data the plots draw
  std::string settings;               // what ran (sizes, epochs, candidates)
  double seconds = 0;
};

StatusOr<ReproduceResult> RunReproduce(const ReproduceOptions& options);

// The report: every row with paper, ours, difference and kind; figures
// referenced by file name (fig_*.png).
std::string ReportMarkdown(const ReproduceResult& result);
std::string ReportHtml(const ReproduceResult& result);
nlohmann::json ReportJson(const ReproduceResult& result);

}  // namespace grace::eval
