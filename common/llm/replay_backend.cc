// Replay: answers looked up by (scene id, action) in precomputed files --
// the MANNERS-DB result CSVs (real flan-t5-xxl / text-davinci-003 answers)
// and the project's JSONL ({"scene_id","action","probs":[5]} per line, as
// `grace data synth` writes sim_llm_<preset>.jsonl).
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/data/llm_results/llm_results.h"
#include "common/llm/backend.h"

namespace grace::llm {
namespace {

struct ReplayAnswer {
  std::vector<double> probs;
  std::string source;  // file:line
};

// Model id and template of the MANNERS-DB result files, by file name.
struct KnownFile {
  std::string_view stem_contains, model_id, template_id;
};
constexpr KnownFile kKnownFiles[] = {
    {"t5", "google/flan-t5-xxl", "zhang-flan-t5"},
    {"davinci", "text-davinci-003", "zhang-davinci"},
};

class ReplayBackend final : public Backend {
 public:
  std::string_view kind() const override { return "replay"; }
  const std::string& model_id() const override { return model_id_; }
  bool simulated() const override { return synthetic_; }
  bool cacheable() const override { return false; }
  std::string_view default_template() const override { return template_; }
  // Replay files hold score answers only, no model to ask about free text:
  // explanations are labelled by the deterministic keyword labeller (as
  // with sim), so a replay stack still takes free-text explanations.
  bool keyword_labeller() const override { return true; }
  bool answers_locally() const override { return true; }
  std::map<std::string, std::string> Details() const override {
    std::string files;
    for (const auto& f : files_) files += (files.empty() ? "" : ",") + f;
    return {{"replay_files", files},
            {"replay_answers", std::to_string(answers_.size())},
            {"explanation_labeller", "keyword (not a language model)"}};
  }

  Status Load(const BackendConfig& config) {
    if (config.replay_files.empty()) {
      return FailedPrecondition("backend replay needs --replay FILE (a MANNERS-DB result CSV or a JSONL file)");
    }
    std::string guessed_model, jsonl_model;
    for (const auto& file : config.replay_files) {
      files_.push_back(file);
      const std::string name = std::filesystem::path(file).filename().string();
      if (name.size() > 6 && name.substr(name.size() - 6) == ".jsonl") {
        GRACE_RETURN_IF_ERROR(LoadJsonl(file, &jsonl_model));
        continue;
      }
      GRACE_ASSIGN_OR_RETURN(const auto rows, data::ReadLlmResultsCsv(file));
      for (const auto& r : rows) {
        Add(r.scene_id, r.action, std::vector<double>(r.probs.begin(), r.probs.end()),
            file + ":" + std::to_string(r.line));
      }
      for (const auto& k : kKnownFiles) {
        if (name.find(k.stem_contains) != std::string::npos && guessed_model.empty()) {
          guessed_model = k.model_id;
          template_ = k.template_id;
        }
      }
      if (guessed_model.empty()) guessed_model = std::filesystem::path(file).stem().string();
    }
    model_id_ = !config.model_id.empty() ? config.model_id
                : !guessed_model.empty() ? guessed_model
                : !jsonl_model.empty()   ? jsonl_model
                                         : "replay";
    spdlog::info("replay: {} answers from {} file(s), model {}", answers_.size(), files_.size(), model_id_);
    return Status::Ok();
  }

  StatusOr<TopK> Query(const BackendQuery& q) override {
    if (!q.scene || q.action == core::Action::kUnspecified) {
      return FailedPrecondition(
          "the replay backend answers only the score queries it has recorded (explanations are labelled by "
          "the keyword labeller, not by a query)");
    }
    auto it = answers_.find({q.scene->id, q.action});
    if (it == answers_.end()) {
      return NotFound("replay has no answer for scene '" + q.scene->id + "' action " +
                      std::string(core::ActionKey(q.action)) + " (" + std::to_string(answers_.size()) +
                      " answers loaded from --replay files)");
    }
    if (static_cast<int>(it->second.probs.size()) < q.choices) {
      return FailedPrecondition("replay answer " + it->second.source + " has fewer letters than asked");
    }
    return TopKFromProbabilities(it->second.probs);
  }

 private:
  void Add(const std::string& scene_id, core::Action action, std::vector<double> probs, std::string source) {
    // The first file that has an answer wins; later duplicates are ignored.
    answers_.emplace(std::make_pair(scene_id, action), ReplayAnswer{std::move(probs), std::move(source)});
  }

  Status LoadJsonl(const std::string& file, std::string* model) {
    std::ifstream in(file);
    if (!in) return FailedPrecondition("cannot read replay file " + file);
    std::string line;
    int n = 0;
    bool all_synthetic = true;
    int loaded = 0;
    while (std::getline(in, line)) {
      ++n;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const std::string where = file + ":" + std::to_string(n);
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object()) return InvalidArgument(where + ": not a JSON object");
      if (!j.contains("scene_id") || !(j["scene_id"].is_string() || j["scene_id"].is_number())) {
        return InvalidArgument(where + ": missing 'scene_id'");
      }
      const std::string scene_id = j["scene_id"].is_string() ? j["scene_id"].get<std::string>() : j["scene_id"].dump();
      if (!j.contains("action") || !j["action"].is_string()) return InvalidArgument(where + ": missing 'action'");
      auto action = core::ParseAction(j["action"].get<std::string>());
      if (!action.ok()) return action.status().WithContext(where);
      if (!j.contains("probs") || !j["probs"].is_array() || j["probs"].size() != 5) {
        return InvalidArgument(where + ": 'probs' must be 5 probabilities for A..E");
      }
      std::vector<double> probs;
      for (const auto& p : j["probs"]) {
        if (!p.is_number() || p.get<double>() < 0 || p.get<double>() > 1) {
          return InvalidArgument(where + ": 'probs' has " + p.dump() + ", expected a probability in [0, 1]");
        }
        probs.push_back(p.get<double>());
      }
      if (j.contains("model") && j["model"].is_string() && model->empty()) *model = j["model"].get<std::string>();
      all_synthetic = all_synthetic && j.value("synthetic", false);
      Add(scene_id, *action, std::move(probs), where);
      ++loaded;
    }
    if (loaded > 0 && all_synthetic) {
      synthetic_ = true;
      if (model->rfind("sim:", 0) != 0 && !model->empty()) *model = "sim:" + *model;
    }
    return Status::Ok();
  }

  std::map<std::pair<std::string, core::Action>, ReplayAnswer> answers_;
  std::vector<std::string> files_;
  std::string model_id_;
  std::string template_ = "zhang-flan-t5";
  bool synthetic_ = false;
};

}  // namespace

StatusOr<std::unique_ptr<Backend>> MakeReplayBackend(const BackendConfig& config) {
  auto b = std::make_unique<ReplayBackend>();
  GRACE_RETURN_IF_ERROR(b->Load(config));
  return std::unique_ptr<Backend>(std::move(b));
}

}  // namespace grace::llm
