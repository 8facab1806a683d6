// `grace eval interactive` (beyond the paper; SYNTHETIC: the twin is the
// only data with per-annotator explanations): how much of the full
// explanation's gain a few questions recover, how the preference memory
// does as a person's past explanations accumulate, and the RMSE for a given
// share of scenes that ask.
//
// Split: a share of the annotators is held out, with every scene they
// annotated; the autoencoder and the gate are trained on the other
// annotators' annotations of the other scenes, so neither a test person
// nor a test scene is seen in training.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/data/dataset.h"
#include "common/eval/llm_scores.h"
#include "common/memory/recall.h"

namespace grace::eval {

struct InteractiveEvalOptions {
  uint64_t seed = 0;
  // Share of annotators held out (with all their scenes).
  double test_annotator_share = 0.2;
  int max_epochs = 200;
  // Questions asked, for the curve (7 = the full explanation).
  std::vector<int> question_counts = {0, 1, 2, 3, 7};
  // Memory recall (the orchestrator's --memory-k, --memory-max-distance);
  // the replay has no clock, so no recency decay unless half_life_steps > 0
  // (one step = one annotation of the person).
  memory::RecallOptions recall;
  double half_life_steps = 0;
  // Ask rates for the budget curve, 0..1.
  std::vector<double> ask_rates = {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  std::function<void(const std::string&)> progress;
};

// dataset: the twin (needs explanations and annotator ids); llm: its LLM
// scores. The JSON has "synthetic": true, "split", "answer_calibration"
// (reliability of whatif's answer probabilities on the held-out people: the
// head's own and the artifact's calibrations), "questions" (per policy
// voi / random / fixed / oracle and the voi variants listed in
// "questions.policies": rmse, pcc and share of the full gain per question
// count, the first question's share and category), "memory" (rmse per
// number of past explanations: with memory, without, full explanation; hit
// rate) and "ask_budget" (rmse per ask rate, the paper's threshold rate).
StatusOr<nlohmann::json> EvalInteractive(const data::Dataset& dataset, const LlmScores& llm,
                                         const InteractiveEvalOptions& options);

}  // namespace grace::eval
