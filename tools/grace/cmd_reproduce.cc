// `grace reproduce --out DIR [--quick]`: runs every figure of the GRACE paper
// the project can compute (common/eval/reproduce.h) and writes DIR/report.md,
// DIR/report.html, DIR/report.json and the PNG figures (drawn by
// tools/grace/reproduce_plots.py with matplotlib). Progress on stderr.
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "common/data/csv/csv.h"
#include "common/eval/reproduce.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

namespace fs = std::filesystem;

struct ReproduceArgs {
  std::string out;
  bool quick = false;
  std::string mannersdb;
  std::string plots = GRACE_REPRODUCE_PLOTS;
  std::string python = "/usr/bin/python3";
  eval::ReproduceOptions options;
};

Status Run(ReproduceArgs a) {
  const auto start = std::chrono::steady_clock::now();
  a.options.quick = a.quick;
  a.options.mannersdb_dir = a.mannersdb.empty() ? client::DefaultMannersDbDir() : a.mannersdb;
  a.options.progress = [start](const std::string& line) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cerr << fmt::format("[reproduce {:6.0f}s] {}\n", s, line);
  };
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) return FailedPrecondition("--out: cannot create '" + a.out + "': " + ec.message());
  if (!fs::exists(a.plots, ec)) return FailedPrecondition("--plots-script: '" + a.plots + "' does not exist");
  GRACE_ASSIGN_OR_RETURN(eval::ReproduceResult r, eval::RunReproduce(a.options));
  const fs::path dir(a.out);
  GRACE_RETURN_IF_ERROR(data::WriteStringToFile((dir / "report.json").string(), eval::ReportJson(r).dump(1) + "\n"));
  GRACE_RETURN_IF_ERROR(data::WriteStringToFile((dir / "report.md").string(), eval::ReportMarkdown(r)));
  GRACE_RETURN_IF_ERROR(data::WriteStringToFile((dir / "report.html").string(), eval::ReportHtml(r)));
  a.options.progress("drawing figures with " + a.python + " " + a.plots);
  const std::string cmd = a.python + " '" + a.plots + "' '" + (dir / "report.json").string() + "' '" + a.out + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    return Internal(fmt::format("the figure script failed (exit {}): {} (needs python3-matplotlib)",
                                WIFEXITED(rc) ? WEXITSTATUS(rc) : rc, cmd));
  }
  a.options.progress(fmt::format("wrote {}/report.md, report.html, report.json and fig_*.png", a.out));
  std::cout << r.conclusion << "\n";
  return Status::Ok();
}

void Register(CLI::App& root) {
  auto a = std::make_shared<ReproduceArgs>();
  CLI::App* c = root.add_subcommand(
      "reproduce",
      "Run Tables I-III (real MANNERS-DB and the SYNTHETIC twin), Fig. 3, the twin's calibration checks and the "
      "explanation-informativeness sensitivity study; write DIR/report.md, report.html and PNG figures");
  c->add_option("--out", a->out, "Output directory (created)")->required();
  c->add_flag("--quick", a->quick, "Small twin, few candidates and epochs (minutes; the ctest)");
  c->add_option("--mannersdb", a->mannersdb,
                "Real MANNERS-DB directory (default: $GRACE_MANNERSDB_DIR or ../shared/data/mannersdb)");
  c->add_option("--threads", a->options.threads, "Worker threads")->default_val(2)->check(CLI::Range(1, 64));
  c->add_option("--seed", a->options.seed, "Twin seed")->default_val(1);
  c->add_option("--scenes-per-robot", a->options.scenes_per_robot,
                "Twin size for the trained models (0: the mode's default)")
      ->default_val(0)
      ->check(CLI::Range(0, 1000));
  c->add_option("--max-epochs", a->options.max_epochs, "Epoch limit of the score models (0: the mode's default)")
      ->default_val(0)
      ->check(CLI::Range(0, 200));
  c->add_option("--gate-candidates", a->options.gate_candidates,
                "Randomized-search candidates per gate row (0: the mode's default)")
      ->default_val(0)
      ->check(CLI::Range(0, 100));
  c->add_option("--plots-script", a->plots, "The figure script")->capture_default_str();
  c->add_option("--python", a->python, "Python with matplotlib")->capture_default_str();
  c->callback([a] {
    const Status st = Run(*a);
    if (!st.ok()) {
      std::cerr << "grace reproduce: " << st.ToString() << "\n";
      ExitCode() = st.code() == StatusCode::kInvalidArgument ? 2 : 1;
    }
  });
}

const CommandGroup kGroup("reproduce", Register);

}  // namespace
}  // namespace grace::cli
