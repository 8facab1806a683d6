#include "common/data/sim_llm/sim_llm.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/data/sim_llm/consensus.h"
#include "common/data/sim_llm/random.h"

namespace grace::data {
namespace {

// ASSUMED targets: the paper's Table II was not available offline (the
// search found only the abstract of arXiv 2409.16879). The whole-data
// RMSE / PCC below are plausible values for LLM scores against individual
// human scores on MANNERS-DB+ (RMSE cannot go below the annotators' own
// spread, about sqrt(1.4) = 1.19; the real flan-t5-xxl and davinci outputs in
// ../shared give RMSE 1.36 / 1.36, PCC 0.08 / 0.16 on MANNERS-DB's test
// scenes), ordered by model strength. Replace them with Table II's
// whole-data row when it is at hand and re-run `grace data calibrate`.
//
// Belief model: mu = 3 + shrink * (consensus - 3) + bias + per-action bias +
// noise * N(0,1); P(j) ~ exp(-(j - mu)^2 / (2 temperature^2)), j = 1..5.
// shrink / bias / noise / temperature were fitted to the targets on the
// default twin (seed 1) by coordinate search on (shrink, noise, bias);
// `grace data calibrate` prints how close each preset lands.
//
//   name            shrink  bias  noise  temp  target RMSE  target PCC
constexpr std::array<SimLlmPreset, 5> kPresets{{
    {"flan-t5-xxl", 0.450, 0.212, 0.650, 1.10, 1.40, 0.15},
    {"llama-3.1-8b", 0.512, 0.463, 0.750, 0.90, 1.42, 0.20},
    {"llama-3.1-70b", 0.838, 0.200, 0.450, 0.80, 1.30, 0.35},
    {"gpt-4o-mini", 0.713, 0.275, 0.500, 0.80, 1.32, 0.32},
    {"gpt-4o", 0.912, -0.163, 0.250, 0.75, 1.26, 0.40},
}};

}  // namespace

std::span<const SimLlmPreset> SimLlmPresets() { return kPresets; }

const SimLlmPreset* FindSimLlmPreset(std::string_view name) {
  for (const auto& p : kPresets) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

bool SimLlmTargetsAreAssumed() { return true; }

std::array<double, 5> SimulatedAnswerProbabilities(const SimLlmPreset& preset, const core::Scene& scene,
                                                   core::Action action) {
  StableHash h;
  h.Add(preset.name).Add(static_cast<uint64_t>(scene.robot)).Add(static_cast<uint64_t>(action));
  for (double v : scene.features) h.Add(v);
  Rng rng(h.value());
  // A systematic misjudgement of each action by each model, fixed per
  // (preset, action): models are not uniformly wrong.
  Rng action_rng(StableHash().Add(preset.name).Add(static_cast<uint64_t>(action)).Add("action-bias").value());
  const double action_bias = 0.25 * Normal(action_rng);
  const double consensus = ConsensusScore(scene, action);
  const double mu = 3.0 + preset.shrink * (consensus - 3.0) + preset.bias + action_bias + preset.noise * Normal(rng);
  std::array<double, 5> p{};
  double total = 0;
  for (int j = 0; j < 5; ++j) {
    const double d = (j + 1) - mu;
    p[j] = std::exp(-d * d / (2 * preset.temperature * preset.temperature));
    total += p[j];
  }
  for (double& v : p) v /= total;
  return p;
}

}  // namespace grace::data
