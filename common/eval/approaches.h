// The score models of Table III (docs/METHOD.md 1.4-1.5) -- from scene features
// (the MLP of Tjomsland et al., a training-mean reference) and correcting
// LLM scores (raw LLM, AE, VAE, DAE, GRACE, GRACE+N) -- and the options of
// their nested, scene-grouped cross-validation (score_cv.h).
//
// Protocol (choices the paper leaves open are recorded in the JSON output):
// - Outer: GroupKFold over annotations grouped by scene, k = 5, seed.
// - Inner: GroupKFold (k = 5, seed + 1 + outer) over the outer training
//   part; inner fold 0 is the validation set that drives ReduceLROnPlateau,
//   early stopping and the choice of the epoch (best validation loss).
//   With a grid of more than one point, each point is trained on the first
//   `inner_rounds` inner splits and the point with the lowest mean
//   validation loss is kept (its inner-fold-0 model is tested).
// - Metrics on the outer test folds: RMSE per fold (mean and population std
//   over the 5 folds), PCC and CCC over all (annotation, action) pairs.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/trainer.h"

namespace grace::eval {

enum class Approach { kTrainMean, kMlp, kRawLlm, kAe, kVae, kDae, kGrace, kGraceN };
std::string_view ApproachName(Approach a);
StatusOr<Approach> ParseApproach(std::string_view name);
bool UsesLlm(Approach a);
bool NeedsExplanations(Approach a);

struct GridPoint {
  double lr = 1e-3;
  int latent = 32;
  nlohmann::json ToJson() const { return {{"lr", lr}, {"latent", latent}}; }
};
// "paper": the paper's grid-search result only (256, 64, latent 32, lr 1e-3);
// "small": latent {16, 32} x lr {1e-3, 3e-4}.
StatusOr<std::vector<GridPoint>> NamedGrid(const std::string& name);

struct EvalOptions {
  int outer_folds = 5;
  int inner_folds = 5;
  int inner_rounds = 1;
  uint64_t seed = 0;
  std::vector<GridPoint> grid = {GridPoint{}};
  std::string grid_name = "paper";
  ml::nn::TrainOptions train;  // lr is overridden by the grid point
  // Progress: called after every trained model (approach, outer fold).
  std::function<void(const std::string& what)> on_model;
  std::function<void(int epoch, double train_loss, double val_loss, double lr)> on_epoch;
};

// The protocol and architecture choices, for JSON outputs and artifacts.
nlohmann::json ProtocolJson(const EvalOptions& options);
ml::nn::AeConfig ConfigFor(Approach approach, int slots, const GridPoint& point);

}  // namespace grace::eval
