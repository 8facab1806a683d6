// grace eval interactive: questions by value of information, the
// preference memory and the ask budget on the twin (SYNTHETIC; see
// common/eval/interactive_eval.h). Plots: scripts/plot_interactive.py.
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "common/data/own_format.h"
#include "common/eval/interactive_eval.h"
#include "common/eval/llm_scores.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

struct Args {
  std::string data, preset = "gpt-4o", json_out;
  eval::InteractiveEvalOptions options;
};

int Run(const Args& a) {
  auto fail = [](const Status& st) {
    std::cerr << "grace eval interactive: " << st.ToString() << "\n";
    return st.code() == StatusCode::kInvalidArgument ? 2 : 1;
  };
  auto ds = data::ReadDataset(a.data);
  if (!ds.ok()) return fail(ds.status());
  if (!ds->synthetic) {
    std::cerr << "grace eval interactive: note: " << a.data
              << " is not marked synthetic; only the twin has per-annotator explanations\n";
  }
  auto llm = eval::LlmScoresFromPreset(*ds, a.preset);
  if (!llm.ok()) return fail(llm.status());
  eval::InteractiveEvalOptions o = a.options;
  o.progress = [](const std::string& s) { std::cerr << "  " << s << "\n"; };
  auto result = eval::EvalInteractive(*ds, *llm, o);
  if (!result.ok()) return fail(result.status());
  const nlohmann::json& j = *result;
  std::cout << "Interactive GRACE on " << ds->source << " with " << llm->name << " -- SYNTHETIC\n\n";
  std::cout << "Questions (RMSE / PCC of the final scores; held-out annotators):\n";
  std::cout << fmt::format("  {:<8}", "asked");
  for (int k : o.question_counts) std::cout << fmt::format(" {:>13}", k);
  std::cout << "\n";
  for (const char* p : {"voi", "random", "fixed"}) {
    std::cout << fmt::format("  {:<8}", p);
    for (const auto& row : j["questions"][p]["curve"]) {
      std::cout << fmt::format(" {:>6.3f}/{:<6.3f}", row["rmse"].get<double>(), row["pcc"].get<double>());
    }
    std::cout << fmt::format("   first question: {:.0f}% of the full gain\n",
                             100 * j["questions"][p]["first_question_share_of_full_gain"].get<double>());
  }
  std::cout << fmt::format("  raw LLM scores: RMSE {:.3f}\n\n", j["questions"]["llm_scores"]["rmse"].get<double>());
  const auto& m = j["memory"]["overall"];
  std::cout << fmt::format(
      "Memory (replayed in order): RMSE with memory {:.3f}, without {:.3f}, full explanation {:.3f}; hit rate "
      "{:.0f}%\n",
      m["with_memory"]["rmse"].get<double>(), m["without"]["rmse"].get<double>(),
      m["full_explanation"]["rmse"].get<double>(), 100 * m["hit_rate"].get<double>());
  std::cout << "\nAsk budget (RMSE by share of scenes that ask):\n ";
  for (const auto& row : j["ask_budget"]["curve"]) {
    std::cout << fmt::format(" {:.0f}%:{:.3f}", 100 * row["ask_rate"].get<double>(), row["rmse"].get<double>());
  }
  std::cout << fmt::format("\n  the paper's threshold ({:.2f}) asks on {:.0f}% of the test scenes\n",
                           j["ask_budget"]["paper_threshold"].get<double>(),
                           100 * j["ask_budget"]["paper_ask_rate"].get<double>());
  if (!a.json_out.empty()) {
    std::ofstream out(a.json_out);
    out << j.dump(2) << "\n";
    if (!out) return fail(Unavailable("cannot write '" + a.json_out + "'"));
    std::cout << "wrote " << a.json_out << "\n";
  }
  return 0;
}

void Register(CLI::App& root) {
  CLI::App* eval = GetOrAddSubcommand(root, "eval", "Evaluate models (the paper's tables)");
  CLI::App* cmd = eval->add_subcommand(
      "interactive",
      "Beyond the paper (SYNTHETIC, the twin): RMSE after 0..7 questions (value of information vs random vs fixed "
      "order), the preference memory over past explanations, RMSE against the ask rate");
  auto a = std::make_shared<Args>();
  cmd->add_option("--data", a->data, "The twin in the project's format (grace data twin)")->required();
  cmd->add_option("--llm", a->preset, "Simulated LLM preset")->capture_default_str();
  cmd->add_option("--seed", a->options.seed, "Seed of the split and training")->capture_default_str();
  cmd->add_option("--test-annotators", a->options.test_annotator_share, "Share of annotators held out")
      ->check(CLI::Range(0.01, 0.99))
      ->capture_default_str();
  cmd->add_option("--max-epochs", a->options.max_epochs, "Epoch limit of the autoencoder")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--memory-k", a->options.recall.k, "Nearest memories used")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--memory-max-distance", a->options.recall.max_distance,
                  "RMS distance per scaled feature beyond which a memory is not similar")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--json", a->json_out, "Also write the results as JSON (input of scripts/plot_interactive.py)");
  cmd->callback([a] { ExitCode() = Run(*a); });
}

CommandGroup kGroup("interactive", Register);

}  // namespace
}  // namespace grace::cli
