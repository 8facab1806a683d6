// `grace reproduce`: every published figure of the GRACE paper that the
// project can compute, beside the project's number, on real MANNERS-DB and
// on the SYNTHETIC MANNERS-DB+ twin, plus the twin's calibration checks, the
// sensitivity of GRACE's gain to how informative explanations are, and
// Fig. 3. The report (Markdown, HTML, JSON for the plots) is written by
// tools/grace/cmd_reproduce.cc.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/data/calibration.h"
#include "common/data/dataset.h"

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

// Statistics of the twin that Table III and Fig. 3 train on, for the
// report's derived paragraphs; they take no training (TwinStatisticsOf).
// NaN = not known: a report.json written before they were recorded
// (FillTwinStatistics computes them again).
struct TwinStatistics {
  static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  // The std of the human scores behind Table III's rows, pooled over
  // annotations and actions: what turns a (RMSE, PCC, CCC) triple into the
  // spread of its predictions (prediction_spread.h).
  double target_std_features = kUnknown;    // the MLP's annotations
  double target_std_correctors = kUnknown;  // AE / VAE / DAE's
  double target_std_grace = kUnknown;       // GRACE's (annotations with explanations)
  double target_std_within_action = kUnknown;  // the correctors', within each action (RMS)
  // Shares of the annotations whose explanation labels human_state busy
  // and available (Fig. 3's vector C).
  double human_state_busy = kUnknown, human_state_available = kUnknown;
  // On scenes like the paper's C (one person on the sofa, no music): the
  // share labelled busy and the largest |human_state reading| (consensus.h).
  double busy_one_on_sofa = kUnknown, reading_one_on_sofa_max = kUnknown;
  // The largest P(busy) a model that knew each scene's human_state reading
  // could give: 0.5 + 0.5 (P(busy) - P(available)) over scenes of one reading.
  double busy_best_case = kUnknown;
  bool known() const;
};

struct ReproduceResult {
  std::vector<Comparison> rows;
  uint64_t twin_seed = 0;
  int twin_scenes_per_robot = 0;  // the twin Table III and Fig. 3 train on
  TwinStatistics twin_statistics;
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

StatusOr<TwinStatistics> TwinStatisticsOf(const data::Dataset& twin);
// For a result read back from an older report.json: regenerates the twin
// (seed and size from the result, or from its settings line) from real
// MANNERS-DB in `mannersdb_dir` and fills twin_statistics. No training.
Status FillTwinStatistics(ReproduceResult& result, const std::string& mannersdb_dir);

// A report.json (ReportJson) read back, to render the report again without
// running anything (`grace reproduce --render-only`).
StatusOr<ReproduceResult> ReportFromJson(const nlohmann::json& json);

// The report: every row with paper, ours, difference and kind; figures
// referenced by file name (fig_*.png).
std::string ReportMarkdown(const ReproduceResult& result);
std::string ReportHtml(const ReproduceResult& result);
nlohmann::json ReportJson(const ReproduceResult& result);

}  // namespace grace::eval
