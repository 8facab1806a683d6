// sim: the twin's simulated LLM (common/data/sim_llm/sim_llm.h). SYNTHETIC: every
// response carries simulated = true. Explanations are labelled by the
// deterministic keyword labeller (labeller.h).
#include "common/data/sim_llm/sim_llm.h"
#include "common/llm/backend.h"

namespace grace::llm {
namespace {

class SimBackend final : public Backend {
 public:
  SimBackend(const data::SimLlmPreset* preset, std::string model_id)
      : preset_(preset), model_id_(std::move(model_id)) {}
  std::string_view kind() const override { return "sim"; }
  const std::string& model_id() const override { return model_id_; }
  bool simulated() const override { return true; }
  bool keyword_labeller() const override { return true; }
  bool answers_locally() const override { return true; }
  // Robot-aware, so that scenes differing only in robot get different keys.
  std::string_view default_template() const override { return "manners-plus"; }
  std::map<std::string, std::string> Details() const override {
    return {{"sim_preset", std::string(preset_->name)}, {"synthetic", "true"}};
  }

  StatusOr<TopK> Query(const BackendQuery& q) override {
    if (!q.scene || q.action == core::Action::kUnspecified) {
      return FailedPrecondition("the sim backend answers score queries only");
    }
    const auto p = data::SimulatedAnswerProbabilities(*preset_, *q.scene, q.action);
    TopK t = TopKFromProbabilities(std::vector<double>(p.begin(), p.end()));
    t.answer = "(simulated)";
    return t;
  }

 private:
  const data::SimLlmPreset* preset_;
  std::string model_id_;
};

}  // namespace

StatusOr<std::unique_ptr<Backend>> MakeSimBackend(const BackendConfig& config) {
  const data::SimLlmPreset* preset = data::FindSimLlmPreset(config.sim_preset);
  if (!preset) {
    std::string known;
    for (const auto& p : data::SimLlmPresets()) known += (known.empty() ? "" : ", ") + std::string(p.name);
    return InvalidArgument("--sim-preset '" + config.sim_preset + "' is not one of " + known);
  }
  std::string id = config.model_id.empty() ? "sim:" + std::string(preset->name) : config.model_id;
  return std::unique_ptr<Backend>(std::make_unique<SimBackend>(preset, std::move(id)));
}

}  // namespace grace::llm
