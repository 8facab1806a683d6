#include "common/eval/approaches.h"

#include "common/ml/nn/dense_kernels.h"

namespace grace::eval {

namespace nn = ml::nn;

std::string_view ApproachName(Approach a) {
  switch (a) {
    case Approach::kTrainMean: return "train-mean";
    case Approach::kMlp: return "mlp";
    case Approach::kRawLlm: return "llm";
    case Approach::kAe: return "ae";
    case Approach::kVae: return "vae";
    case Approach::kDae: return "dae";
    case Approach::kGrace: return "grace";
    case Approach::kGraceN: return "grace+n";
  }
  return "?";
}

StatusOr<Approach> ParseApproach(std::string_view name) {
  for (Approach a : {Approach::kTrainMean, Approach::kMlp, Approach::kRawLlm, Approach::kAe, Approach::kVae,
                     Approach::kDae, Approach::kGrace, Approach::kGraceN})
    if (ApproachName(a) == name) return a;
  return InvalidArgument("unknown approach/variant '" + std::string(name) +
                         "' (train-mean, mlp, llm, ae, vae, dae, grace, grace+n)");
}

bool UsesLlm(Approach a) { return a != Approach::kTrainMean && a != Approach::kMlp; }
bool NeedsExplanations(Approach a) { return a == Approach::kGrace || a == Approach::kGraceN; }

StatusOr<std::vector<GridPoint>> NamedGrid(const std::string& name) {
  if (name == "paper") return std::vector<GridPoint>{GridPoint{1e-3, 32}};
  if (name == "small")
    return std::vector<GridPoint>{GridPoint{1e-3, 32}, GridPoint{3e-4, 32}, GridPoint{1e-3, 16}, GridPoint{3e-4, 16}};
  return InvalidArgument("unknown --grid '" + name + "' (paper, small)");
}

nn::AeConfig ConfigFor(Approach approach, int slots, const GridPoint& point) {
  nn::AeConfig c;
  c.slots = slots;
  c.latent = point.latent;
  c.explanations = NeedsExplanations(approach);
  c.variational = approach == Approach::kVae;
  c.input_noise = (approach == Approach::kDae || approach == Approach::kGraceN) ? 0.2 : 0.0;
  return c;
}

nlohmann::json ProtocolJson(const EvalOptions& o) {
  nlohmann::json grid = nlohmann::json::array();
  for (const auto& g : o.grid) grid.push_back(g.ToJson());
  return {{"outer_folds", o.outer_folds},
          {"inner_folds", o.inner_folds},
          {"inner_rounds", o.inner_rounds},
          {"grouping", "by scene (GroupKFold): no scene in two of train / validation / test"},
          {"validation", "inner fold 0 of the outer training part; drives LR schedule, early stopping, and the kept "
                         "epoch (best validation loss)"},
          {"grid_name", o.grid_name},
          {"grid", grid},
          {"grid_selection", "lowest mean validation loss over the first inner_rounds inner splits"},
          {"seed", o.seed},
          {"training", o.train.ToJson()},
          {"rmse_std", "population std (ddof 0) of the per-outer-fold RMSE"},
          {"pcc_ccc", "over all (annotation, action) pairs of the outer test folds pooled"},
          {"mlp_baseline", {{"inputs", "scene features (+ robot one-hot), min-max scaled on the training part"},
                            {"hidden", {128, 64}},
                            {"activation", "relu"},
                            {"output", "sigmoid on (s-1)/4"}}},
          {"correction_test_input", "(c0, S_LLM, E_human); explanation generation pairs are training-only"},
          {"dense_kernels", std::string(nn::kernels::Active())}};
}

}  // namespace grace::eval
