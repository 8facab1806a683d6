// Training the corrector the autoencoder service serves: one model of an
// approach (approaches.h) on all scenes with LLM scores, a grouped 20%
// validation split for early stopping, wrapped as a GRACE model artifact.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/data/dataset.h"
#include "common/eval/approaches.h"
#include "common/eval/llm_scores.h"
#include "common/ml/nn/answer_calibration.h"
#include "common/ml/nn/grace_model.h"

namespace grace::eval {

struct TrainAeOptions {
  Approach approach = Approach::kGrace;
  ml::nn::TrainOptions train;
  GridPoint point;
  uint64_t seed = 0;
};
StatusOr<std::unique_ptr<ml::GraceModel>> TrainCorrector(const data::Dataset& dataset, const LlmScores& llm,
                                                         const TrainAeOptions& options);

// For whatif's answer probabilities (common/ml/nn/answer_calibration.h):
// per annotation with an explanation and LLM scores, and per category, the
// explanation head's E'_c on the LLM scores with nothing known (condition
// c0, every label 0.5, as whatif's first pass) and the person's label
// decoded to -1 / 0 / +1. Empty for a model without an explanation head.
std::vector<ml::AnswerSample> AnswerSamples(const ml::GraceModel& model, const data::Dataset& dataset,
                                            const LlmScores& llm, const std::vector<int>& annotations);

// TrainCorrector stores, for a model with an explanation head,
// "answer_calibrations": {"temperature": .., "three_way": ..} fitted on its
// validation fold (scenes the network did not fit; a fit that fails is
// {"error": why}) and "answer_calibration_reliability" (both and the raw
// head on the same fold; in-sample for the fits, so only a sanity check:
// grace eval interactive measures them on held-out people).

// Fingerprint of the data a model saw (scenes, scores, labels, LLM scores):
// FNV-1a 64, hex.
std::string TrainingDataHash(const data::Dataset& dataset, const LlmScores* llm, const std::vector<int>& annotations);

}  // namespace grace::eval
