// The gate artifact loader (common/ml/gate/gate_artifact.h) on any bytes: a
// loaded predictor must also answer (a zero row and a row of ones), since a
// payload that loads but cannot predict is what would reach serving.
#include <cstdint>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "common/ml/gate/gate_artifact.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  auto predictor = grace::ml::GatePredictor::FromJson(j);
  if (!predictor.ok()) return 0;
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(2, (*predictor)->feature_count());
  x.row(1).setOnes();
  (void)(*predictor)->CheckedPredict(x);
  return 0;
}
