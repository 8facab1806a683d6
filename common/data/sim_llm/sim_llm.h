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

// One row of the GRACE paper's Table II (MANNERS-DB+): the model's scores
// against every human score, RMSE (its std as published) / PCC / CCC.
struct PublishedLlmRow {
  double rmse, rmse_std, pcc, ccc;
};

struct SimLlmPreset {
  std::string_view name;      // "gpt-4o"
  // Belief model (sim_llm.cc): mu = 3 + shrink * (consensus - 3) + bias +
  // action bias + noise * N(0, 1); P(j) ~ exp(-(j - mu)^2 / (2 temperature^2)).
  double shrink;              // how much of the consensus' departure from 3 the model sees
  double bias;                // constant offset of the model's belief
  double noise;               // sd of the scene x action belief noise
  double temperature;         // spread of the answer distribution (score units)
  double action_bias_sd;      // sd of the model's fixed misjudgement of each action
  // The paper's Table II rows for this model: the calibration targets
  // (whole is fitted; uncertain and certain are predictions of the twin).
  PublishedLlmRow whole, uncertain, certain;
};

std::span<const SimLlmPreset> SimLlmPresets();
const SimLlmPreset* FindSimLlmPreset(std::string_view name);

// Probabilities of A..E, summing to 1.
std::array<double, 5> SimulatedAnswerProbabilities(const SimLlmPreset& preset, const core::Scene& scene,
                                                   core::Action action);

}  // namespace grace::data
