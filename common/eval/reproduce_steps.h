// Internal to `grace reproduce` (reproduce.cc runs the tables, and
// reproduce_figures.cc Fig. 3 and the sensitivity study): the budget of a
// run and the two helpers every step uses. Not for other callers.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/data/dataset.h"
#include "common/eval/reproduce.h"
#include "common/eval/score_cv.h"

namespace grace::eval::internal {

// The budget of each mode. Full is what one run on the shared 2-core machine
// affords (README: wall time); quick is the ctest (under 5 minutes).
struct Budget {
  int scenes_per_robot, max_epochs, gate_candidates, outer_folds, inner_folds;
  std::vector<std::string> gate_rows;
  std::vector<double> shares;
  int sensitivity_scenes_per_robot;
};

// The score evaluations' folds and epochs for this budget.
EvalOptions ScoreOptions(const Budget& b, uint64_t seed);
// Reports one line of progress.
void Say(const ReproduceOptions& o, const std::string& line);
// Adds one row to the report.
void Add(ReproduceResult& r, std::string section, std::string item, double paper, double ours, std::string kind,
         std::string note = "");

// A section of the report derived from the rows and the twin's statistics
// (reproduce_derived.cc), rendered by both writers.
struct DerivedSection {
  std::string title;
  std::vector<std::string> header;              // no table when empty
  std::vector<std::vector<std::string>> cells;  // one row per model
  std::vector<std::string> paragraphs;
};
// After Table III's twin rows: what each triple says about its predictions' spread.
DerivedSection SpreadSection(const ReproduceResult& r);
// After Fig. 3's rows: why the twin does not read vector C as the paper does.
DerivedSection FigureThreeNote(const ReproduceResult& r);

Status FigureThree(ReproduceResult& r, const data::Dataset& twin, const Budget& b, const ReproduceOptions& o,
                   nlohmann::json& fig);
Status Sensitivity(ReproduceResult& r, const data::Dataset& real, const Budget& b, const ReproduceOptions& o);

}  // namespace grace::eval::internal
