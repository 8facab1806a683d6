// Internal to common/eval: training one score model of an approach on given
// annotations and predicting with it, shared by Table III's fold runner
// (score_cv.cc) and the served corrector's training (corrector_training.cc).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "common/data/dataset.h"
#include "common/eval/approaches.h"
#include "common/eval/llm_scores.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/mlp.h"
#include "common/ml/nn/trainer.h"

namespace grace::eval {

// Min-max scaling of the MLP baseline's scene features, fitted on its
// training annotations.
struct FeatureScaler {
  Eigen::VectorXf min, range;
};

// A model trained on one inner split, with its validation loss.
struct Trained {
  double val_loss = 0;
  ml::nn::TrainReport report;
  std::unique_ptr<ml::nn::Autoencoder> ae;
  std::unique_ptr<ml::nn::MlpRegressor> mlp;
  FeatureScaler scaler;
};

// Trains `approach` on the train annotations, validating on val (ReduceLR,
// early stopping and the kept epoch follow the validation loss).
Trained TrainOne(const data::Dataset& ds, const LlmScores* llm, Approach approach, const GridPoint& point,
                 const std::vector<int>& train, const std::vector<int>& val, const EvalOptions& o, uint64_t seed);

// Predictions (n x slots, 1..5 scale) for the test annotations.
std::vector<std::vector<double>> Predict(const data::Dataset& ds, const LlmScores* llm, Approach approach,
                                         const Trained* model, const std::vector<int>& train,
                                         const std::vector<int>& test);

// The annotations an approach can use: with LLM scores when it corrects
// them, with explanation labels when it reads them.
std::vector<int> Participating(const data::Dataset& ds, const LlmScores* llm, Approach approach);

// from[p] for every p in positions.
std::vector<int> Pick(const std::vector<int>& from, const std::vector<int>& positions);

}  // namespace grace::eval
