// Tiny gate artifacts trained in the test (logistic regression, no nested
// CV) on a made-up dataset where odd scenes have annotators who disagree.
#pragma once

#include <string>

#include "common/api/convert.h"
#include "common/data/dataset.h"
#include "common/eval/gate_training.h"
#include "common/ml/gate/gate_artifact.h"
#include "tests/services/common/loopback.h"

namespace grace::testing {

inline data::Dataset TinyGateDataset(core::DatasetKind kind, int seed) {
  data::Dataset d;
  d.kind = kind;
  d.source = "tiny(seed=" + std::to_string(seed) + ")";
  d.synthetic = true;
  const int slots = core::ActionSlotCount(kind);
  for (int i = 0; i < 40; ++i) {
    const bool disagree = i % 2 == 1;
    // Disagreement comes with many people close by, so a gate can learn it.
    auto proto = MakeScene("s" + std::to_string(i), disagree ? 6 + (i + seed) % 3 : 1 + (i + seed) % 2,
                           disagree ? 0.4 + 0.05 * (i % 5) : 2.0 + 0.1 * (i % 7), i % 4 < 2);
    if (kind == core::DatasetKind::kMannersDbPlus) proto.set_robot(static_cast<grace::v1::Robot>(1 + i % 3));
    d.scenes.push_back(*api::SceneFromProto(proto, "scene"));
    for (int a = 0; a < 4; ++a) {
      data::Annotation ann;
      ann.scene_index = i;
      for (int s = 0; s < slots; ++s) {
        ann.scores.push_back(disagree ? (a % 2 ? 1.0 : 5.0) : 3.0 + ((s + a + seed) % 2));
      }
      d.annotations.push_back(ann);
    }
  }
  return d;
}

inline std::string WriteTinyGate(const std::string& path, core::DatasetKind kind, int seed) {
  eval::TrainGateOptions options;
  options.seed = static_cast<uint64_t>(seed);
  options.run_nested_cv = false;
  options.cv.inner_folds = 2;
  options.cv.outer_folds = 2;
  options.cv.candidates = 2;
  options.cv.threads = 1;
  options.kmeans_restarts = 2;
  auto artifact = eval::TrainGateArtifact(TinyGateDataset(kind, seed), *ml::ParseGateSpec("lr"), options);
  if (!artifact.ok()) throw std::runtime_error("training the tiny gate: " + artifact.status().message());
  const std::string tmp = path + ".tmp";
  if (!ml::WriteGateArtifact(*artifact, tmp).ok()) throw std::runtime_error("cannot write " + tmp);
  std::rename(tmp.c_str(), path.c_str());
  return (*artifact)["model_id"].get<std::string>();
}

}  // namespace grace::testing
