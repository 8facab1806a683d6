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

namespace {

// The categories a scene's what-if asks about: those not in `asked`.
std::vector<core::Category> OpenCategories(const AskedMask& asked) {
  std::vector<core::Category> open;
  for (const auto& spec : core::Categories()) {
    if (!asked[static_cast<size_t>(spec.category)]) open.push_back(spec.category);
  }
  return open;
}

// Writes one scene's 1 + 2 x open.size() input rows from `first`: row 0
// what is known; rows 1 + 2k (yes) and 2 + 2k (no): category open[k]
// answered.
void FillRows(const Eigen::Ref<const Eigen::RowVectorXf>& llm, const Eigen::Ref<const Eigen::RowVectorXf>& known,
              const std::vector<core::Category>& open, Eigen::Index first, Eigen::MatrixXf* scores,
              Eigen::MatrixXf* labels) {
  const Eigen::Index rows = 1 + 2 * static_cast<Eigen::Index>(open.size());
  scores->middleRows(first, rows) = llm.replicate(rows, 1);
  labels->middleRows(first, rows) = known.replicate(rows, 1);
  for (size_t k = 0; k < open.size(); ++k) {
    const int c = static_cast<int>(open[k]);
    const int yes = core::QuestionFor(open[k]).yes_pole;
    (*labels)(first + static_cast<Eigen::Index>(1 + 2 * k), c) = static_cast<float>(core::EncodeLabel(yes));
    (*labels)(first + static_cast<Eigen::Index>(2 + 2 * k), c) = static_cast<float>(core::EncodeLabel(-yes));
  }
}

// One scene's result from its rows [first, first + 1 + 2 x open.size()) of
// the correction's output. The rows are copied into vectors of their own
// before any reduction, so the sums run over the same buffers whatever the
// scene's place in the output.
WhatifResult ReadResult(const GraceModel& model, const GraceModel::Output& out, Eigen::Index first,
                        Eigen::Index total_rows, const std::vector<core::Category>& open,
                        const WhatifOptions& options) {
  WhatifResult result;
  result.current = out.scores.row(first);
  const bool has_head = out.explanations.rows() == total_rows && model.has_explanations();
  result.questions.reserve(open.size());
  for (size_t k = 0; k < open.size(); ++k) {
    const int c = static_cast<int>(open[k]);
    const int yes = core::QuestionFor(open[k]).yes_pole;
    // Without a head every answer is equally likely (and "neither" never).
    const AnswerCalibration head_rule;
    const AnswerProbabilities p =
        has_head ? (options.calibration != nullptr ? *options.calibration : head_rule)
                       .Probabilities(c, static_cast<double>(out.explanations(first, c)), options.min_probability)
                 : AnswerProbabilities{0.5, 0.5, 0.0};
    WhatifQuestion q;
    q.category = open[k];
    q.p_neither = p.neither;
    for (int a = 0; a < 2; ++a) {
      WhatifAnswer& answer = q.answers[static_cast<size_t>(a)];
      answer.pole = a == 0 ? yes : -yes;
      answer.probability = answer.pole > 0 ? p.positive : p.negative;
      answer.scores = out.scores.row(first + static_cast<Eigen::Index>(1 + 2 * k + a));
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

}  // namespace

WhatifResult WhatifScene(const GraceModel& model, const Eigen::RowVectorXf& llm, const Eigen::RowVectorXf& known,
                         const AskedMask& asked, const WhatifOptions& options) {
  if (llm.size() != model.slot_count() || known.size() != core::kCategoryCount) return {};
  const std::vector<core::Category> open = OpenCategories(asked);
  const Eigen::Index rows = 1 + 2 * static_cast<Eigen::Index>(open.size());
  Eigen::MatrixXf scores(rows, llm.size()), labels(rows, known.size());
  FillRows(llm, known, open, 0, &scores, &labels);
  const GraceModel::Output out = model.Correct(scores, labels);
  if (out.scores.rows() != rows) return {};
  return ReadResult(model, out, 0, rows, open, options);
}

std::vector<WhatifResult> Whatif(const GraceModel& model, const Eigen::MatrixXf& llm_scores,
                                 const Eigen::MatrixXf& known, double min_probability) {
  if (llm_scores.cols() != model.slot_count() || known.cols() != core::kCategoryCount ||
      known.rows() != llm_scores.rows()) {
    return {};
  }
  const Eigen::Index n = llm_scores.rows();
  if (n == 0) return {};
  WhatifOptions options;
  options.min_probability = min_probability;
  std::vector<WhatifResult> results;
  results.reserve(static_cast<size_t>(n));
  // Scenes' rows run together, kWhatifScenesPerPass scenes (at most 15 rows
  // each) to a correction: the inference kernel gives every row the same
  // bits at any place in any batch (nn::kernels::DenseForwardPerColumn), so
  // this answers exactly what one pass per scene did, without a pass's fixed
  // cost per scene; the cap bounds the activations (a 10,000-item request in
  // one pass would be 150,000 rows of every hidden layer, hundreds of MB).
  std::vector<std::vector<core::Category>> open;
  std::vector<Eigen::Index> first;
  for (Eigen::Index begin = 0; begin < n; begin += kWhatifScenesPerPass) {
    const Eigen::Index count = std::min<Eigen::Index>(kWhatifScenesPerPass, n - begin);
    open.assign(static_cast<size_t>(count), {});
    first.assign(static_cast<size_t>(count), 0);
    Eigen::Index total = 0;
    for (Eigen::Index i = 0; i < count; ++i) {
      AskedMask asked;
      for (int c = 0; c < core::kCategoryCount; ++c) {
        asked[static_cast<size_t>(c)] = IsAnswered(known(begin + i, c));
      }
      open[static_cast<size_t>(i)] = OpenCategories(asked);
      first[static_cast<size_t>(i)] = total;
      total += 1 + 2 * static_cast<Eigen::Index>(open[static_cast<size_t>(i)].size());
    }
    Eigen::MatrixXf scores(total, llm_scores.cols()), labels(total, known.cols());
    for (Eigen::Index i = 0; i < count; ++i) {
      FillRows(llm_scores.row(begin + i), known.row(begin + i), open[static_cast<size_t>(i)],
               first[static_cast<size_t>(i)], &scores, &labels);
    }
    const GraceModel::Output out = model.Correct(scores, labels);
    if (out.scores.rows() != total) return {};
    for (Eigen::Index i = 0; i < count; ++i) {
      results.push_back(
          ReadResult(model, out, first[static_cast<size_t>(i)], total, open[static_cast<size_t>(i)], options));
    }
  }
  return results;
}

}  // namespace grace::ml
