// Value of information of the explanation questions (beyond the paper): for
// each category a person has not answered yet, what the corrected scores
// would be if the answer were yes or no, how likely each answer is, and so
// how much asking is expected to change the scores. The robot asks the
// category with the largest expected change first.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "common/core/explanation.h"
#include "common/ml/nn/answer_calibration.h"
#include "common/ml/nn/grace_model.h"

namespace grace::ml {

struct WhatifAnswer {
  int pole = 0;               // +1 or -1
  double probability = 0.0;   // how likely the person gives this answer
  Eigen::RowVectorXf scores;  // the correction with this answer, 1..5
};

struct WhatifQuestion {
  core::Category category = core::Category::kHumanState;
  std::array<WhatifAnswer, 2> answers;  // the "yes" pole first (core::QuestionFor)
  // P("neither": the person names no pole; the scores do not move). 0 with
  // the head's own probabilities, so the two answers' sum to 1.
  double p_neither = 0.0;
  // sum over answers of probability x RMS(scores - current scores).
  double expected_change = 0.0;
  // sum over answers of probability x MSE(scores - current scores): the
  // expected reduction of the expected squared error of the served scores
  // if each answer's scores are the mean of the truth given that answer
  // (E|y - s_now|^2 - E|y - s_answer|^2 = sum_a p_a |s_a - s_now|^2).
  double expected_squared_change = 0.0;
};

// What the questions are ranked by.
enum class VoiCriterion { kExpectedChange, kExpectedSquaredChange };

struct WhatifOptions {
  double min_probability = 0.02;
  // Answer probabilities from the head's E'_c; nullptr = the head itself
  // (P(+) = E'_c clamped, no "neither"), whatif's original rule.
  const AnswerCalibration* calibration = nullptr;
  VoiCriterion criterion = VoiCriterion::kExpectedChange;
};

struct WhatifResult {
  // The correction with what is known (unanswered categories 0.5).
  Eigen::RowVectorXf current;
  // One per unanswered category, largest expected_change first (ties in
  // category order).
  std::vector<WhatifQuestion> questions;
};

// A category counts as answered when its label is not 0.5.
bool IsAnswered(double label);

// llm_scores: rows x model.slot_count() in 1..5; known: rows x 7 encoded
// labels (0.5 = not answered). Per scene 1 + 2 x (unanswered categories)
// <= 15 rows through the correction path (c0), kWhatifScenesPerPass scenes'
// rows to a pass; the inference kernel gives a row the same bits at any
// place in any batch, so a scene's questions do not depend on its
// neighbours and equal WhatifScene's for it.
// Answer probabilities come from the explanation head of the current pass:
// P(+1) = E'_c, clamped to [min_probability, 1 - min_probability]; a model
// without an explanation head gives 0.5 each. Empty when a column count is
// wrong.
inline constexpr long kWhatifScenesPerPass = 64;
std::vector<WhatifResult> Whatif(const GraceModel& model, const Eigen::MatrixXf& llm_scores,
                                 const Eigen::MatrixXf& known, double min_probability = 0.02);

// One scene, with the asked categories given explicitly (a person may
// answer "neither", which leaves the label at 0.5 but is not asked again).
// Empty current scores when a column count is wrong.
using AskedMask = std::array<bool, core::kCategoryCount>;
WhatifResult WhatifScene(const GraceModel& model, const Eigen::RowVectorXf& llm_scores,
                         const Eigen::RowVectorXf& known, const AskedMask& asked, double min_probability = 0.02);
// The same with a calibration of the answer probabilities and a criterion
// (largest first, ties in category order).
WhatifResult WhatifScene(const GraceModel& model, const Eigen::RowVectorXf& llm_scores,
                         const Eigen::RowVectorXf& known, const AskedMask& asked, const WhatifOptions& options);

}  // namespace grace::ml
