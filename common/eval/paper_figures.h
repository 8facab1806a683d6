// The GRACE paper's published figures (../shared/paper/, docs/METHOD.md)
// that `grace reproduce` sets beside the project's: Table I, Table III and
// Fig. 3. Table II's rows live with the simulated-LLM presets they calibrate
// (common/data/sim_llm/sim_llm.cc); the clusters' log-variance statistics
// with the twin's calibration (common/data/calibration.cc).
#pragma once

#include <array>
#include <string_view>

namespace grace::eval::paper {

// Table I: balanced accuracy / macro F1 / macro precision; `ov` is the
// parenthesised variant (oversampling, or bagging for SVM), NaN-free: -1
// where the paper has none.
struct GateRow {
  std::string_view name;       // the paper's row label
  std::string_view family;     // ml::ParseGateSpec name of the plain variant ("" for human)
  std::string_view variant;    // the parenthesised variant's spec name ("" if none)
  double db[3], db_variant[3];          // MANNERS-DB
  double plus[3], plus_variant[3];      // MANNERS-DB+
};
inline constexpr std::array<GateRow, 7> kTableOne{{
    {"human", "", "", {0.50, 0.49, 0.50}, {-1, -1, -1}, {0.45, 0.44, 0.45}, {-1, -1, -1}},
    {"LR", "lr", "", {0.60, 0.59, 0.59}, {-1, -1, -1}, {0.56, 0.55, 0.55}, {-1, -1, -1}},
    {"RF", "rf", "", {0.61, 0.60, 0.60}, {-1, -1, -1}, {0.54, 0.54, 0.54}, {-1, -1, -1}},
    {"GB (Ov)", "gb", "gb_oversampled", {0.58, 0.57, 0.58}, {0.60, 0.59, 0.59}, {0.52, 0.51, 0.53}, {0.53, 0.53, 0.53}},
    {"KNN (Ov)", "knn", "knn_oversampled", {0.60, 0.59, 0.60}, {0.59, 0.58, 0.59}, {0.52, 0.48, 0.56}, {0.53, 0.52, 0.53}},
    {"MLP (Ov)", "mlp", "mlp_oversampled", {0.59, 0.58, 0.61}, {0.58, 0.57, 0.57}, {0.52, 0.47, 0.60}, {0.54, 0.53, 0.54}},
    {"SVM (B)", "svm", "svm_bagging", {0.63, 0.62, 0.62}, {0.64, 0.63, 0.64}, {0.55, 0.55, 0.55}, {0.55, 0.55, 0.55}},
}};

// Table III (MANNERS-DB+), RMSE / PCC / CCC.
struct ScoreCell {
  double rmse, pcc, ccc;
};
inline constexpr ScoreCell kMlpOnFeatures{1.21, 0.42, 0.39};
inline constexpr ScoreCell kGraceGpt4oLeftSide{1.10, 0.52, 0.48};
// Columns: the simulated-LLM presets in SimLlmPresets() order (flan-t5-xxl,
// llama-3.1-8b, llama-3.1-70b, gpt-4o-mini, gpt-4o).
struct CorrectorRow {
  std::string_view approach;  // eval::ParseApproach name
  std::array<ScoreCell, 5> cells;
};
inline constexpr std::array<CorrectorRow, 5> kTableThree{{
    {"ae", {{{1.22, 0.45, 0.42}, {1.28, 0.34, 0.32}, {1.23, 0.44, 0.40}, {1.22, 0.46, 0.42}, {1.21, 0.47, 0.43}}}},
    {"vae", {{{1.23, 0.43, 0.40}, {1.23, 0.43, 0.40}, {1.23, 0.43, 0.40}, {1.22, 0.46, 0.42}, {1.22, 0.46, 0.43}}}},
    {"dae", {{{1.22, 0.44, 0.41}, {1.28, 0.34, 0.31}, {1.24, 0.41, 0.38}, {1.22, 0.45, 0.41}, {1.22, 0.46, 0.43}}}},
    {"grace", {{{1.08, 0.56, 0.52}, {1.09, 0.55, 0.51}, {1.08, 0.56, 0.52}, {1.08, 0.57, 0.52}, {1.09, 0.57, 0.52}}}},
    {"grace+n", {{{1.08, 0.56, 0.52}, {1.09, 0.56, 0.51}, {1.08, 0.56, 0.52}, {1.07, 0.56, 0.52}, {1.07, 0.57, 0.53}}}},
}};
// GRACE's RMSE gain over the best no-explanation corrector, per LLM: the
// range the sensitivity study marks.
inline constexpr double kGraceGainLow = 0.12, kGraceGainHigh = 0.19;

// Fig. 3: three score vectors (MANNERS-DB+ action order) and the paper's
// top-3 explanations (category key, pole +1/-1, probability).
struct Fig3Explanation {
  std::string_view category;
  int pole;
  double probability;
};
struct Fig3Case {
  std::string_view name;
  std::array<double, 9> scores;
  std::array<Fig3Explanation, 3> top;
};
inline constexpr std::array<Fig3Case, 3> kFigureThree{{
    {"A", {5, 5, 5, 4, 4, 5, 5, 5, 3}, {{{"safety", +1, 0.82}, {"crowd", +1, 0.80}, {"robot_proximity", +1, 0.80}}}},
    {"B", {1, 1, 4, 4, 4, 2, 2, 2, 5}, {{{"robot_proximity", -1, 0.73}, {"crowd", -1, 0.72}, {"robot_direction", +1, 0.68}}}},
    {"C", {2, 5, 4, 4, 3, 4, 4, 2, 3}, {{{"human_state", -1, 0.72}, {"robot_capability", +1, 0.62}, {"robot_direction", -1, 0.57}}}},
}};

}  // namespace grace::eval::paper
