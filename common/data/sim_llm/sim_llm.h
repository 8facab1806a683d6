// The simulated LLM of the twin: per scene x action a distribution over the
// answers A..E (scores 1..5), deterministic (a hash of preset, scene
// features, robot and action seeds its noise), so it works at serving time on
// any scene without human scores. One preset per model of the GRACE paper's
// Table II. For demos, tests and load tests only: SYNTHETIC.
#pragma once

#include <array>
#include <span>
#include <string>
#include <string_view>

#include "common/core/schema.h"

namespace grace::data {

struct SimLlmPreset {
  std::string_view name;      // "gpt-4o"
  double shrink;              // how much of the consensus' departure from 3 the model sees
  double bias;                // constant offset of the model's belief
  double noise;               // sd of the scene x action belief noise
  double temperature;         // spread of the answer distribution (score units)
  double target_rmse;         // whole-data RMSE vs human scores this preset is calibrated to
  double target_pcc;          // whole-data PCC vs human scores
};

std::span<const SimLlmPreset> SimLlmPresets();
const SimLlmPreset* FindSimLlmPreset(std::string_view name);

// Probabilities of A..E, summing to 1.
std::array<double, 5> SimulatedAnswerProbabilities(const SimLlmPreset& preset, const core::Scene& scene,
                                                   core::Action action);

// True when the calibration targets are assumed (the paper's Table II was
// not available offline); see sim_llm.cc.
bool SimLlmTargetsAreAssumed();

}  // namespace grace::data
