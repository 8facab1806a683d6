// `grace reproduce --out DIR [--quick]`: runs every figure of the GRACE paper
// the project can compute (common/eval/reproduce.h) and writes DIR/report.md,
// DIR/report.html, DIR/report.json and the PNG figures (drawn by
// tools/grace/reproduce_plots.py with matplotlib). Progress on stderr.
// `grace reproduce --render-only DIR` writes report.md, report.html and the
// figures again from DIR/report.json, training nothing.
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/data/csv/csv.h"
#include "common/eval/reproduce.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

namespace fs = std::filesystem;

struct ReproduceArgs {
  std::string out;
  std::string render_only;
  bool quick = false;
  std::string mannersdb;
  std::string plots = GRACE_REPRODUCE_PLOTS;
  std::string python = "/usr/bin/python3";
  eval::ReproduceOptions options;
};

// report.md, report.html and the figures from a result; report.json too
// unless the result was read from it.
Status WriteReport(const ReproduceArgs& a, const std::string& out, const eval::ReproduceResult& r, bool write_json) {
  const fs::path dir(out);
  if (write_json) {
    GRACE_RETURN_IF_ERROR(data::WriteStringToFile((dir / "report.json").string(), eval::ReportJson(r).dump(1) + "\n"));
  }
  GRACE_RETURN_IF_ERROR(data::WriteStringToFile((dir / "report.md").string(), eval::ReportMarkdown(r)));
  GRACE_RETURN_IF_ERROR(data::WriteStringToFile((dir / "report.html").string(), eval::ReportHtml(r)));
  a.options.progress("drawing figures with " + a.python + " " + a.plots);
  const std::string cmd = a.python + " '" + a.plots + "' '" + (dir / "report.json").string() + "' '" + out + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    return Internal(fmt::format("the figure script failed (exit {}): {} (needs python3-matplotlib)",
                                WIFEXITED(rc) ? WEXITSTATUS(rc) : rc, cmd));
  }
  a.options.progress(
      fmt::format("wrote {}/report.md, report.html{} and fig_*.png", out, write_json ? ", report.json" : ""));
  return Status::Ok();
}

// Reads DIR/report.json; the twin's statistics that an older file lacks are
// computed again from the twin it names (no training).
// A full run's report.json is about 90 KB; anything far larger is not one.
constexpr std::uintmax_t kMaxReportJsonBytes = 16u << 20;

Status RenderOnly(const ReproduceArgs& a) {
  const std::string path = (fs::path(a.render_only) / "report.json").string();
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) return FailedPrecondition("--render-only: cannot read '" + path + "': " + ec.message());
  if (size > kMaxReportJsonBytes) {
    return InvalidArgument(fmt::format("--render-only: '{}' is {} bytes, over the {} a report.json can be", path,
                                       size, kMaxReportJsonBytes));
  }
  GRACE_ASSIGN_OR_RETURN(const std::string text, data::ReadFileToString(path));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidArgument("--render-only: '" + path + "' is not JSON");
  GRACE_ASSIGN_OR_RETURN(eval::ReproduceResult r, eval::ReportFromJson(j));
  if (!r.twin_statistics.known()) {
    a.options.progress("report.json has no twin statistics: generating the twin it names from " +
                       a.options.mannersdb_dir);
    GRACE_RETURN_IF_ERROR(eval::FillTwinStatistics(r, a.options.mannersdb_dir));
  }
  return WriteReport(a, a.render_only, r, false);
}

Status Run(ReproduceArgs a) {
  const auto start = std::chrono::steady_clock::now();
  a.options.quick = a.quick;
  a.options.mannersdb_dir = a.mannersdb.empty() ? client::DefaultMannersDbDir() : a.mannersdb;
  a.options.progress = [start](const std::string& line) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cerr << fmt::format("[reproduce {:6.0f}s] {}\n", s, line);
  };
  std::error_code ec;
  if (!fs::exists(a.plots, ec)) return FailedPrecondition("--plots-script: '" + a.plots + "' does not exist");
  if (a.out.empty() == a.render_only.empty()) {
    return InvalidArgument(
        "give exactly one of --out DIR (run everything) and --render-only DIR (re-render DIR/report.json)");
  }
  if (!a.render_only.empty()) return RenderOnly(a);
  fs::create_directories(a.out, ec);
  if (ec) return FailedPrecondition("--out: cannot create '" + a.out + "': " + ec.message());
  GRACE_ASSIGN_OR_RETURN(eval::ReproduceResult r, eval::RunReproduce(a.options));
  GRACE_RETURN_IF_ERROR(WriteReport(a, a.out, r, true));
  std::cout << r.conclusion << "\n";
  return Status::Ok();
}

void Register(CLI::App& root) {
  auto a = std::make_shared<ReproduceArgs>();
  CLI::App* c = root.add_subcommand(
      "reproduce",
      "Run Tables I-III (real MANNERS-DB and the SYNTHETIC twin), Fig. 3, the twin's calibration checks and the "
      "explanation-informativeness sensitivity study; write DIR/report.md, report.html and PNG figures");
  c->add_option("--out", a->out, "Output directory (created)");
  c->add_option("--render-only", a->render_only,
                "Write DIR/report.md, report.html and the figures again from DIR/report.json; trains nothing");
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
