// `grace prompt` (print the prompt a template builds for a scene and action)
// and `grace cache import|export|stats` (the llm service's L2 top-k cache:
// warm-up from the MANNERS-DB result files, JSONL export and import).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/data/llm_results/llm_results.h"
#include "common/data/own_format.h"
#include "common/llm/l2_cache.h"
#include "common/llm/prompt.h"
#include "common/llm/scorer.h"
#include "tools/grace/command.h"
#include "tools/grace/progress.h"

namespace grace::cli {
namespace {

int Fail(const std::string& cmd, const Status& st) {
  std::cerr << "grace " << cmd << ": " << st.ToString() << "\n";
  return st.code() == StatusCode::kInvalidArgument ? 2 : 1;
}

struct PromptOptions {
  std::string template_id = "zhang-flan-t5";
  std::string data;
  std::string scene;
  std::string action;
};

int RunPrompt(const PromptOptions& o) {
  auto tmpl = llm::FindPromptTemplate(o.template_id);
  if (!tmpl.ok()) return Fail("prompt", tmpl.status());
  auto ds = data::ReadDataset(o.data);
  if (!ds.ok()) return Fail("prompt", ds.status());
  const core::Scene* scene = nullptr;
  for (const auto& s : ds->scenes) {
    if (s.id == o.scene) {
      scene = &s;
      break;
    }
  }
  if (!scene) return Fail("prompt", NotFound("scene '" + o.scene + "' is not in " + o.data));
  std::vector<core::Action> actions;
  if (o.action.empty()) {
    actions = core::SceneActions(ds->kind, scene->using_circle());
  } else {
    auto a = core::ParseAction(o.action, scene->using_circle());
    if (!a.ok()) return Fail("prompt", a.status());
    actions.push_back(*a);
  }
  for (size_t i = 0; i < actions.size(); ++i) {
    const llm::Prompt p = (*tmpl)->Build(*scene, actions[i]);
    if (actions.size() > 1) std::cout << (i ? "\n" : "") << "### " << core::ActionKey(actions[i]) << "\n";
    if (!p.system.empty()) std::cout << "[system]\n" << p.system << "\n[user]\n";
    std::cout << p.text << "\n";
  }
  return 0;
}

struct CacheOptions {
  std::string l2;
  std::vector<std::string> files;
  std::string model_id;
  std::string template_id;
  std::string out;
};

StatusOr<std::unique_ptr<llm::L2Cache>> OpenCache(const std::string& spec) {
  GRACE_ASSIGN_OR_RETURN(std::unique_ptr<llm::L2Cache> l2, llm::OpenL2Cache(spec));
  if (!l2) return InvalidArgument("--cache-l2 none has nothing to import into or export from");
  return l2;
}

// The MANNERS-DB result files' model and template, by file name.
void GuessModel(const std::string& file, std::string* model, std::string* tmpl) {
  const std::string name = std::filesystem::path(file).filename().string();
  if (name.find("davinci") != std::string::npos) {
    *model = "text-davinci-003";
    *tmpl = "zhang-davinci@1";
  } else if (name.find("t5") != std::string::npos) {
    *model = "google/flan-t5-xxl";
    *tmpl = "zhang-flan-t5@1";
  }
}

int RunImport(const CacheOptions& o) {
  auto l2 = OpenCache(o.l2);
  if (!l2.ok()) return Fail("cache import", l2.status());
  int64_t imported = 0, duplicates = 0;
  for (const auto& file : o.files) {
    std::vector<llm::CacheRecord> records;
    if (file.size() > 6 && file.substr(file.size() - 6) == ".jsonl") {
      std::ifstream in(file);
      if (!in) return Fail("cache import", FailedPrecondition("cannot read " + file));
      std::string line;
      int n = 0;
      while (std::getline(in, line)) {
        ++n;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        auto r = llm::ParseRecord(line, file + ":" + std::to_string(n));
        if (!r.ok()) return Fail("cache import", r.status());
        records.push_back(std::move(*r));
      }
    } else {
      std::string model = o.model_id, tmpl = o.template_id;
      std::string guessed_model, guessed_tmpl;
      GuessModel(file, &guessed_model, &guessed_tmpl);
      if (model.empty()) model = guessed_model;
      if (tmpl.empty()) tmpl = guessed_tmpl;
      if (model.empty() || tmpl.empty()) {
        return Fail("cache import", InvalidArgument("cannot tell the model and template of " + file +
                                                    "; give --model-id and --template"));
      }
      auto t = llm::FindPromptTemplate(tmpl);
      if (!t.ok()) return Fail("cache import", t.status());
      auto rows = data::ReadLlmResultsCsv(file);
      if (!rows.ok()) return Fail("cache import", rows.status());
      for (const auto& row : *rows) {
        llm::CacheRecord r;
        r.model_id = model;
        r.template_key = (*t)->Key();
        r.k = 5;
        r.prompt = row.prompt;  // byte for byte what the template builds (tested)
        r.topk = llm::TopKFromProbabilities(std::vector<double>(row.probs.begin(), row.probs.end()));
        records.push_back(std::move(r));
      }
    }
    Progress progress("import " + std::filesystem::path(file).filename().string(),
                      static_cast<int64_t>(records.size()));
    std::map<std::string, int> seen;
    for (const auto& r : records) {
      const auto key = r.Key();
      // MANNERS-DB has identical prompts for different scenes; the first answer is kept.
      if (seen[key.Hex()]++ > 0) {
        ++duplicates;
        progress.Add(1);
        continue;
      }
      Status s = (*l2)->Put(key, r);
      if (!s.ok()) return Fail("cache import", s);
      ++imported;
      progress.Add(1);
    }
    progress.Finish();
  }
  nlohmann::json j{{"imported", imported}, {"skipped_duplicate_prompts", duplicates}, {"l2", (*l2)->location()}};
  auto n = (*l2)->Count();
  if (n.ok()) j["l2_entries"] = *n;
  std::cout << j.dump(2) << "\n";
  return 0;
}

int RunExport(const CacheOptions& o) {
  auto l2 = OpenCache(o.l2);
  if (!l2.ok()) return Fail("cache export", l2.status());
  std::ofstream file;
  std::ostream* out = &std::cout;
  if (!o.out.empty() && o.out != "-") {
    file.open(o.out, std::ios::trunc);
    if (!file) return Fail("cache export", FailedPrecondition("cannot write " + o.out));
    out = &file;
  }
  int64_t n = 0;
  Status s = (*l2)->ForEach([&](const llm::CacheRecord& r) {
    *out << llm::SerializeRecord(r) << "\n";
    ++n;
    return Status::Ok();
  });
  if (!s.ok()) return Fail("cache export", s);
  if (out != &std::cout) std::cerr << "grace cache export: " << n << " entries to " << o.out << "\n";
  return 0;
}

int RunStats(const CacheOptions& o) {
  auto l2 = OpenCache(o.l2);
  if (!l2.ok()) return Fail("cache stats", l2.status());
  std::map<std::pair<std::string, std::string>, int64_t> by_model;
  int64_t total = 0;
  Status s = (*l2)->ForEach([&](const llm::CacheRecord& r) {
    ++by_model[{r.model_id, r.template_key}];
    ++total;
    return Status::Ok();
  });
  if (!s.ok()) return Fail("cache stats", s);
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& [k, n] : by_model) groups.push_back({{"model_id", k.first}, {"template", k.second}, {"entries", n}});
  nlohmann::json j{{"kind", (*l2)->kind()}, {"location", (*l2)->location()}, {"entries", total}, {"by_model", groups}};
  std::cout << j.dump(2) << "\n";
  return 0;
}

void Register(CLI::App& root) {
  auto prompt_opts = std::make_shared<PromptOptions>();
  CLI::App* prompt = root.add_subcommand("prompt", "Print the prompt a template builds for one scene and action");
  std::string templates;
  for (const auto& t : llm::PromptTemplates()) templates += (templates.empty() ? "" : ", ") + t.Key();
  prompt->add_option("--template", prompt_opts->template_id, "Template id[@version]: " + templates)
      ->capture_default_str();
  prompt->add_option("--data", prompt_opts->data, "Dataset: MANNERS-DB CSV or the project's CSV/JSONL")->required();
  prompt->add_option("--scene", prompt_opts->scene, "Scene id (MANNERS-DB: the Stamp)")->required();
  prompt->add_option("--action", prompt_opts->action, "Action key (carry_drinks); default: every action of the scene");
  prompt->callback([prompt_opts] { ExitCode() = RunPrompt(*prompt_opts); });

  auto o = std::make_shared<CacheOptions>();
  o->l2 = llm::DefaultL2Spec();
  if (const char* env = std::getenv("GRACE_CACHE_L2"); env && *env) o->l2 = env;
  CLI::App* cache = GetOrAddSubcommand(root, "cache", "The llm service's L2 top-k cache (SQLite file or Redis)");
  auto add_l2 = [&](CLI::App* cmd) {
    cmd->add_option("--cache-l2", o->l2, "sqlite:PATH or redis://HOST:PORT[/DB] (env GRACE_CACHE_L2)")
        ->capture_default_str();
  };
  CLI::App* import = cache->add_subcommand(
      "import", "Import MANNERS-DB result CSVs (warm-up: keys for their model and Zhang template) or exported JSONL");
  add_l2(import);
  import->add_option("files", o->files, "manners_db_t5_results.csv, manners_db_davinci_results.csv, *.jsonl")
      ->required();
  import->add_option("--model-id", o->model_id, "Model id for CSV files (default: from the file name)");
  import->add_option("--template", o->template_id, "Template for CSV files (default: from the file name)");
  import->callback([o] { ExitCode() = RunImport(*o); });
  CLI::App* exp = cache->add_subcommand("export", "Write every entry as JSONL (one record per line)");
  add_l2(exp);
  exp->add_option("--out", o->out, "Output file (default: stdout)");
  exp->callback([o] { ExitCode() = RunExport(*o); });
  CLI::App* stats = cache->add_subcommand("stats", "Entries per model and template");
  add_l2(stats);
  stats->callback([o] { ExitCode() = RunStats(*o); });
}

static CommandGroup kGroup("llm", Register);

}  // namespace
}  // namespace grace::cli
