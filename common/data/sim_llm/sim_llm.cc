#include "common/data/sim_llm/sim_llm.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/data/sim_llm/consensus.h"
#include "common/data/sim_llm/random.h"

namespace grace::data {
namespace {

// Targets: the GRACE paper's Table II on MANNERS-DB+ (../shared/paper,
// docs/METHOD.md 1.3), RMSE (std) / PCC / CCC of each model's expected score
// against every human score, for the whole data and the two weak-label
// clusters.
//
// Belief parameters (twin generator version 3): fitted by
// `grace data calibrate --fit-sim-llm` (data::FitSimLlmPreset, Nelder-Mead
// on (shrink, bias, log noise, log temperature) minimising the squared
// distance of whole-data RMSE, PCC and CCC to the targets, on the default
// twin: seed 1, 3 x 1,000 resampled scenes). The uncertain and certain rows
// are not fitted: they are the twin's predictions, checked against the
// paper. Why the fitted models look as they do: the paper's CCC is far below
// its PCC (flan-t5 0.25 / 0.08), which only an LLM whose expected scores
// vary little across scenes (sd ~0.2-0.6 against the humans' ~1.3) and sit
// off the humans' mean gives; the fit finds that (small shrink, a
// temperature that pulls expected scores towards 3, a constant bias).
// llama-3.1-8b's RMSE of 1.59 needs a large bias (+1.8 before the
// temperature pulls it back); gpt-4o's PCC 0.34 with CCC 0.23 a belief that
// follows the consensus closely (shrink 1.46) behind a wide answer
// distribution. The fit reaches every whole-data target to 0.001 (seed 1).
//
//   name, shrink, bias, noise, temperature, action bias sd,
//   Table II whole, uncertain, certain: {RMSE, RMSE std, PCC, CCC}
constexpr std::array<SimLlmPreset, 5> kPresets{{
    {"flan-t5-xxl", 0.473, 0.050, 0.298, 1.877, 0.25,
     {1.30, 0.46, 0.25, 0.08}, {1.48, 0.47, 0.25, 0.07}, {1.21, 0.43, 0.26, 0.09}},
    {"llama-3.1-8b", 0.187, 1.804, 0.370, 1.518, 0.25,
     {1.59, 0.64, 0.15, 0.03}, {1.76, 0.70, 0.15, 0.03}, {1.50, 0.58, 0.15, 0.04}},
    {"llama-3.1-70b", 0.246, 0.674, 0.184, 1.525, 0.25,
     {1.37, 0.52, 0.20, 0.05}, {1.56, 0.54, 0.19, 0.04}, {1.27, 0.49, 0.20, 0.05}},
    {"gpt-4o-mini", 0.440, 0.589, 0.419, 0.997, 0.25,
     {1.39, 0.51, 0.26, 0.14}, {1.54, 0.53, 0.23, 0.12}, {1.31, 0.47, 0.27, 0.15}},
    {"gpt-4o", 1.464, -1.345, 1.010, 1.836, 0.25,
     {1.37, 0.51, 0.34, 0.23}, {1.54, 0.54, 0.32, 0.20}, {1.28, 0.47, 0.35, 0.24}},
}};

}  // namespace

std::span<const SimLlmPreset> SimLlmPresets() { return kPresets; }

const SimLlmPreset* FindSimLlmPreset(std::string_view name) {
  for (const auto& p : kPresets) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

std::array<double, 5> SimulatedAnswerProbabilities(const SimLlmPreset& preset, const core::Scene& scene,
                                                   core::Action action) {
  StableHash h;
  h.Add(preset.name).Add(static_cast<uint64_t>(scene.robot)).Add(static_cast<uint64_t>(action));
  for (double v : scene.features) h.Add(v);
  Rng rng(h.value());
  // A systematic misjudgement of each action by each model, fixed per
  // (preset, action): models are not uniformly wrong.
  Rng action_rng(StableHash().Add(preset.name).Add(static_cast<uint64_t>(action)).Add("action-bias").value());
  const double action_bias = preset.action_bias_sd * Normal(action_rng);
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
