#include "common/ml/nn/whatif.h"

#include <algorithm>
#include <cmath>

namespace grace::ml {

bool IsAnswered(double label) { return std::abs(label - core::kNeutralLabel) > 1e-6; }

namespace {

double MsChange(const Eigen::RowVectorXf& a, const Eigen::RowVectorXf& b) {
  if (a.size() == 0) return 0.0;
  return static_cast<double>((a - b).squaredNorm()) / static_cast<double>(a.size());
}

}  // namespace

WhatifResult WhatifScene(const GraceModel& model, const Eigen::RowVectorXf& llm, const Eigen::RowVectorXf& known,
                         const AskedMask& asked, double min_probability) {
  WhatifOptions o;
  o.min_probability = min_probability;
  return WhatifScene(model, llm, known, asked, o);
}

WhatifResult WhatifScene(const GraceModel& model, const Eigen::RowVectorXf& llm, const Eigen::RowVectorXf& known,
                         const AskedMask& asked, const WhatifOptions& options) {
  if (llm.size() != model.slot_count() || known.size() != core::kCategoryCount) return {};
  std::vector<core::Category> open;
  for (const auto& spec : core::Categories()) {
    if (!asked[static_cast<size_t>(spec.category)]) open.push_back(spec.category);
  }
  const Eigen::Index rows = 1 + 2 * static_cast<Eigen::Index>(open.size());
  Eigen::MatrixXf scores = llm.replicate(rows, 1);
  Eigen::MatrixXf labels = known.replicate(rows, 1);
  // Row 0: what is known; rows 1 + 2k (yes) and 2 + 2k (no): category open[k] answered.
  for (size_t k = 0; k < open.size(); ++k) {
    const int c = static_cast<int>(open[k]);
    const int yes = core::QuestionFor(open[k]).yes_pole;
    labels(static_cast<Eigen::Index>(1 + 2 * k), c) = static_cast<float>(core::EncodeLabel(yes));
    labels(static_cast<Eigen::Index>(2 + 2 * k), c) = static_cast<float>(core::EncodeLabel(-yes));
  }
  const GraceModel::Output out = model.Correct(scores, labels);
  WhatifResult result;
  if (out.scores.rows() != rows) return result;
  result.current = out.scores.row(0);
  const bool has_head = out.explanations.rows() == rows && model.has_explanations();
  for (size_t k = 0; k < open.size(); ++k) {
    const int c = static_cast<int>(open[k]);
    const int yes = core::QuestionFor(open[k]).yes_pole;
    // Without a head every answer is equally likely (and "neither" never).
    const AnswerCalibration head_rule;
    const AnswerProbabilities p =
        has_head ? (options.calibration != nullptr ? *options.calibration : head_rule)
                       .Probabilities(c, static_cast<double>(out.explanations(0, c)), options.min_probability)
                 : AnswerProbabilities{0.5, 0.5, 0.0};
    WhatifQuestion q;
    q.category = open[k];
    q.p_neither = p.neither;
    for (int a = 0; a < 2; ++a) {
      WhatifAnswer& answer = q.answers[static_cast<size_t>(a)];
      answer.pole = a == 0 ? yes : -yes;
      answer.probability = answer.pole > 0 ? p.positive : p.negative;
      answer.scores = out.scores.row(static_cast<Eigen::Index>(1 + 2 * k + a));
      const double ms = MsChange(answer.scores, result.current);
      q.expected_change += answer.probability * std::sqrt(ms);
      q.expected_squared_change += answer.probability * ms;
    }
    result.questions.push_back(std::move(q));
  }
  const bool squared = options.criterion == VoiCriterion::kExpectedSquaredChange;
  std::stable_sort(result.questions.begin(), result.questions.end(),
                   [squared](const WhatifQuestion& a, const WhatifQuestion& b) {
                     return squared ? a.expected_squared_change > b.expected_squared_change
                                    : a.expected_change > b.expected_change;
                   });
  return result;
}

std::vector<WhatifResult> Whatif(const GraceModel& model, const Eigen::MatrixXf& llm_scores,
                                 const Eigen::MatrixXf& known, double min_probability) {
  if (llm_scores.cols() != model.slot_count() || known.cols() != core::kCategoryCount ||
      known.rows() != llm_scores.rows()) {
    return {};
  }
  std::vector<WhatifResult> results;
  results.reserve(static_cast<size_t>(llm_scores.rows()));
  for (Eigen::Index i = 0; i < llm_scores.rows(); ++i) {
    AskedMask asked;
    for (int c = 0; c < core::kCategoryCount; ++c) asked[static_cast<size_t>(c)] = IsAnswered(known(i, c));
    results.push_back(WhatifScene(model, llm_scores.row(i), known.row(i), asked, min_probability));
    if (results.back().current.size() == 0) return {};
  }
  return results;
}

}  // namespace grace::ml
