// The autoencoder artifact loader (common/ml/nn/grace_model.h) on any
// bytes: a loaded model must also correct and explain one scene.
#include <cstdint>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/ml/nn/grace_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  auto model = grace::ml::GraceModel::FromJson(j);
  if (!model.ok()) return 0;
  const int slots = (*model)->slot_count();
  const Eigen::MatrixXf scores = Eigen::MatrixXf::Constant(1, slots, 3.0f);
  const Eigen::MatrixXf labels = Eigen::MatrixXf::Constant(1, 7, 0.5f);
  (void)(*model)->CorrectScenes(scores, labels);
  (void)(*model)->ExplainScenes(scores);
  return 0;
}
