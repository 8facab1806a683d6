// A trained GRACE autoencoder (or a no-explanation corrector) loaded from its
// artifact, for the autoencoder service and the CLI (trained by
// common/eval/corrector_training.h). Artifact format: one
// JSON file, {"format": "grace.autoencoder", "version": 1, "model_id",
// "variant", "dataset_kind", "slots", "actions", "categories",
// "architecture": {...}, "training": {...}, "metrics": {...},
// "weights": {"encoding": "base64-f32le-rowmajor", "tensors": [...]}}.
// Everything but "weights" is metadata().
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/core/schema.h"
#include "common/core/status.h"
#include "common/ml/nn/autoencoder.h"

namespace grace::ml {

inline constexpr int kGraceArtifactVersion = 1;
inline constexpr char kGraceArtifactFormat[] = "grace.autoencoder";

class GraceModel {
 public:
  static StatusOr<std::unique_ptr<GraceModel>> Load(const std::string& path);
  static StatusOr<std::unique_ptr<GraceModel>> FromJson(const nlohmann::json& artifact);
  // Wraps a trained network. metadata must hold at least model_id and
  // variant; format, version, kind, slots, actions, categories and
  // architecture are filled in here.
  static std::unique_ptr<GraceModel> FromTrained(core::DatasetKind kind, nn::Autoencoder network,
                                                 nlohmann::json metadata);

  Status Save(const std::string& path) const;
  nlohmann::json ToJson() const;

  core::DatasetKind kind() const { return kind_; }
  int slot_count() const { return network_.config().slots; }
  const std::string& model_id() const { return model_id_; }
  const nlohmann::json& metadata() const { return metadata_; }
  // True for GRACE variants (explanation branch; Explain is meaningful).
  bool has_explanations() const { return network_.config().explanations; }
  const nn::Autoencoder& network() const { return network_; }

  struct Output {
    Eigen::MatrixXf scores;        // rows x slots, 1..5
    Eigen::MatrixXf explanations;  // rows x 7, in [0,1]
  };
  // Score correction, condition c0. llm_scores: rows x slots in 1..5
  // (scaled inside); labels: rows x 7 encoded (v+1)/2 (ignored by the
  // no-explanation correctors). Column counts must match (else both outputs
  // are empty); callers validate values. Thread-safe.
  Output Correct(const Eigen::MatrixXf& llm_scores, const Eigen::MatrixXf& labels) const;
  // Explanation generation, condition c1, E_noise = 0.5. Thread-safe.
  Output Explain(const Eigen::MatrixXf& human_scores) const;

  // The same for serving, one scene per row, in one batch. Inference runs
  // on position-independent products (Dense::Infer), so a scene gets the
  // same bits whether it comes alone, in an AssessBatch or grouped from a
  // stream (a GEMM would round a row by where it sits in the batch: the FMA
  // kernels' remainder rows). Scores are clamped to 1..5 as above. Empty
  // outputs when a column count is wrong or there are no rows.
  Output CorrectScenes(const Eigen::MatrixXf& llm_scores, const Eigen::MatrixXf& labels) const;
  Output ExplainScenes(const Eigen::MatrixXf& human_scores) const;

 private:
  GraceModel(core::DatasetKind kind, nn::Autoencoder network, nlohmann::json metadata);
  // FromJson without its exception backstop.
  static StatusOr<std::unique_ptr<GraceModel>> FromJsonChecked(const nlohmann::json& artifact);
  Output Run(float condition, const Eigen::MatrixXf& scores, const Eigen::MatrixXf* labels) const;

  core::DatasetKind kind_;
  nn::Autoencoder network_;
  nlohmann::json metadata_;
  std::string model_id_;
};

// Slot names of a dataset kind for artifacts: action keys, the shared 8th
// MANNERS-DB slot as "cleaning|starting_conversation".
nlohmann::json SlotNames(core::DatasetKind kind);

}  // namespace grace::ml
