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

// Fingerprint of the data a model saw (scenes, scores, labels, LLM scores):
// FNV-1a 64, hex.
std::string TrainingDataHash(const data::Dataset& dataset, const LlmScores* llm, const std::vector<int>& annotations);

}  // namespace grace::eval
