// `grace reproduce`: the report's derived sections, computed from the rows
// and the twin's statistics without training, so `--render-only` can add
// them to a report.json written before they existed: what the Table III
// triples say about the spread of the predictions (prediction_spread.h),
// and why the twin does not read Fig. 3's vector C as the paper does.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <regex>

#include "common/core/explanation.h"
#include "common/data/mannersdb.h"
#include "common/data/sim_llm/consensus.h"
#include "common/data/sim_llm/scene_features.h"
#include "common/data/twin.h"
#include "common/eval/llm_scores.h"
#include "common/eval/paper_figures.h"
#include "common/eval/prediction_spread.h"
#include "common/eval/reproduce_steps.h"
#include "common/eval/score_training.h"

namespace grace::eval {

bool TwinStatistics::known() const {
  for (double v :
       {target_std_features, target_std_correctors, target_std_grace, target_std_within_action, human_state_busy,
        human_state_available, busy_one_on_sofa, reading_one_on_sofa_max, busy_best_case}) {
    if (std::isnan(v)) return false;
  }
  return true;
}

StatusOr<TwinStatistics> TwinStatisticsOf(const data::Dataset& twin) {
  TwinStatistics s;
  // Every preset scores every twin scene, so one preset's participants are
  // every preset's.
  GRACE_ASSIGN_OR_RETURN(const LlmScores llm, LlmScoresFromPreset(twin, "gpt-4o"));
  s.target_std_features = PooledScoreStd(twin, Participating(twin, nullptr, Approach::kMlp));
  s.target_std_correctors = PooledScoreStd(twin, Participating(twin, &llm, Approach::kAe));
  s.target_std_grace = PooledScoreStd(twin, Participating(twin, &llm, Approach::kGrace));
  s.target_std_within_action = WithinActionScoreStd(twin, Participating(twin, &llm, Approach::kAe));
  // human_state labels: overall, on the paper's Scene C (one person on the
  // sofa, no music), and per value of the scene's human_state reading, the
  // best a model that knew the reading exactly could say for "busy".
  constexpr int kHuman = static_cast<int>(core::Category::kHumanState);
  struct Count {
    long busy = 0, available = 0, all = 0;
  };
  Count overall, sofa;
  double sofa_reading = 0;  // the largest |reading| of such a scene
  std::map<long, Count> by_reading;
  for (const auto& a : twin.annotations) {
    if (!a.explanation) continue;
    const core::Scene& scene = twin.scenes[a.scene_index];
    const double v = (*a.explanation)[kHuman];
    const bool one_on_sofa =
        scene.features[data::kNumberOfPeopleOnSofa] == 1 && scene.features[data::kMusicPlaying] == 0;
    const double reading = data::SceneReadings(scene)[kHuman];
    if (one_on_sofa) sofa_reading = std::max(sofa_reading, std::abs(reading));
    Count& r = by_reading[std::lround(reading * 20)];
    for (Count* c : {&overall, one_on_sofa ? &sofa : nullptr, &r}) {
      if (c == nullptr) continue;
      c->busy += v < 0.25;
      c->available += v > 0.75;
      ++c->all;
    }
  }
  auto share = [](long n, long of) { return of > 0 ? static_cast<double>(n) / of : TwinStatistics::kUnknown; };
  s.human_state_busy = share(overall.busy, overall.all);
  s.human_state_available = share(overall.available, overall.all);
  s.busy_one_on_sofa = share(sofa.busy, sofa.all);
  s.reading_one_on_sofa_max = sofa.all > 0 ? sofa_reading : TwinStatistics::kUnknown;
  s.busy_best_case = 0;
  constexpr long kMinGroup = 20;  // annotations; smaller groups are noise
  for (const auto& [key, c] : by_reading) {
    if (c.all >= kMinGroup)
      s.busy_best_case = std::max(s.busy_best_case, 0.5 + 0.5 * share(c.busy - c.available, c.all));
  }
  return s;
}

Status FillTwinStatistics(ReproduceResult& r, const std::string& mannersdb_dir) {
  if (r.twin_statistics.known()) return Status::Ok();
  if (r.twin_scenes_per_robot <= 0) {
    // report.json files written before the twin's seed and size were
    // recorded say them in the settings line only.
    std::smatch m;
    static const std::regex kSettings(R"(twin seed (\d+), (\d+) scenes per robot)");
    if (!std::regex_search(r.settings, m, kSettings)) {
      return FailedPrecondition(
          "report.json: neither 'twin' nor 'settings' names the twin's seed and size (settings: '" + r.settings + "')");
    }
    r.twin_seed = std::stoull(m[1].str());
    r.twin_scenes_per_robot = std::stoi(m[2].str());
  }
  GRACE_ASSIGN_OR_RETURN(const data::Dataset real, data::ReadMannersDbCsv(mannersdb_dir + "/not_normallized.csv"));
  data::TwinOptions t;
  t.seed = r.twin_seed;
  t.scenes_per_robot = r.twin_scenes_per_robot;
  GRACE_ASSIGN_OR_RETURN(const data::Dataset twin, data::GenerateTwin(real, t));
  GRACE_ASSIGN_OR_RETURN(r.twin_statistics, TwinStatisticsOf(twin));
  return Status::Ok();
}

namespace internal {
namespace {

std::string Range(double lo, double hi, int digits = 2) {
  return std::abs(hi - lo) < 0.5 * std::pow(10.0, -digits) ? fmt::format("{:.{}f}", lo, digits)
                                                           : fmt::format("{:.{}f}-{:.{}f}", lo, digits, hi, digits);
}

struct MinMax {
  double lo = INFINITY, hi = -INFINITY;
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return lo > hi; }
};

struct Triple {
  double rmse = NAN, pcc = NAN, ccc = NAN;
  bool complete() const { return !std::isnan(rmse) && !std::isnan(pcc) && !std::isnan(ccc); }
};

// A section rendered from a result whose twin statistics were never filled.
DerivedSection NotComputed(DerivedSection d) {
  d.paragraphs.push_back("Not computed: the twin's statistics are unknown (render with `--render-only`).");
  return d;
}

}  // namespace

DerivedSection SpreadSection(const ReproduceResult& r) {
  DerivedSection d;
  d.title = "CCC and the spread of the predictions (Table III, twin; derived from the triples, no retraining)";
  const TwinStatistics& st = r.twin_statistics;
  if (!st.known()) return NotComputed(std::move(d));
  // The triples, in row order: item "X RMSE" / "X PCC" / "X CCC".
  std::vector<std::string> order;
  std::map<std::string, std::pair<Triple, Triple>> by_model;  // paper, ours
  for (const auto& c : r.rows) {
    if (c.section.rfind("Table III, MANNERS-DB+", 0) != 0) continue;
    const size_t space = c.item.rfind(' ');
    if (space == std::string::npos) continue;
    const std::string model = c.item.substr(0, space), metric = c.item.substr(space + 1);
    if (metric != "RMSE" && metric != "PCC" && metric != "CCC") continue;
    if (!by_model.count(model)) order.push_back(model);
    auto& [paper, ours] = by_model[model];
    double Triple::*field = metric == "RMSE" ? &Triple::rmse : metric == "PCC" ? &Triple::pcc : &Triple::ccc;
    paper.*field = c.paper;
    ours.*field = c.ours;
  }
  constexpr double kHalfUnit = 0.005;  // the paper prints two digits
  d.header = {"model",
              "sy (twin)",
              "paper RMSE / PCC / CCC",
              "paper k at sy",
              "sy where the paper's triple is possible",
              "MSE-optimal CCC at the paper's PCC",
              "ours RMSE / PCC / CCC",
              "ours k",
              "ours k / PCC"};
  MinMax ours_ratio, paper_k, paper_pcc, paper_ratio, optimal_ccc, paper_ccc, impossible_hi, all_hi;
  int impossible = 0, triples = 0, possible_within_action = 0;
  for (const std::string& model : order) {
    const auto& [paper, ours] = by_model[model];
    const bool features = model.rfind("MLP", 0) == 0 || model.find("(left side)") != std::string::npos;
    const bool grace = !features && model.rfind("grace", 0) == 0;
    const double sy = features ? st.target_std_features : grace ? st.target_std_grace : st.target_std_correctors;
    std::vector<std::string> row = {model, fmt::format("{:.3f}", sy), "-", "-", "-", "-", "-", "-", "-"};
    if (paper.complete()) {
      const auto spread = SpreadFromTriple(paper.rmse, paper.pcc, paper.ccc, sy);
      const auto range = PossibleTargetStd(paper.rmse, paper.pcc, paper.ccc, kHalfUnit);
      if (spread.ok() && range.ok()) {
        const bool possible = sy >= range->lo && sy <= range->hi;
        ++triples;
        impossible += !possible;
        possible_within_action += st.target_std_within_action >= range->lo && st.target_std_within_action <= range->hi;
        all_hi.Add(range->hi);
        if (!possible) impossible_hi.Add(range->hi);
        paper_k.Add(spread->k);
        paper_pcc.Add(paper.pcc);
        paper_ccc.Add(paper.ccc);
        paper_ratio.Add(spread->k / paper.pcc);
        const double optimal = 2 * paper.pcc * paper.pcc / (1 + paper.pcc * paper.pcc);
        optimal_ccc.Add(optimal);
        row[2] = fmt::format("{:.2f} / {:.2f} / {:.2f}", paper.rmse, paper.pcc, paper.ccc);
        row[3] = fmt::format("{:.3f}", spread->k);
        row[4] = fmt::format("{:.3f}-{:.3f}{}", range->lo, range->hi, possible ? "" : " (twin's sy outside)");
        row[5] = fmt::format("{:.3f}", optimal);
      }
    }
    if (ours.complete()) {
      const auto spread = SpreadFromTriple(ours.rmse, ours.pcc, ours.ccc, sy);
      if (spread.ok()) {
        ours_ratio.Add(spread->k / ours.pcc);
        row[6] = fmt::format("{:.3f} / {:.3f} / {:.3f}", ours.rmse, ours.pcc, ours.ccc);
        row[7] = fmt::format("{:.3f}", spread->k);
        row[8] = fmt::format("{:.2f}", spread->k / ours.pcc);
      }
    }
    d.cells.push_back(std::move(row));
  }
  d.paragraphs.push_back(fmt::format(
      "With pooled moments, MSE = sy^2 + sp^2 - 2 PCC sy sp + (mean_t - mean_p)^2 and CCC = 2 PCC sy sp / (MSE + 2 PCC "
      "sy sp), so an (RMSE, PCC, CCC) triple alone fixes sy sp; with the std sy of the human scores (this twin: "
      "{:.3f} for the MLP's annotations, {:.3f} for the correctors', {:.3f} for GRACE's) it gives the predictions' "
      "std sp and k = sp / sy. The offset (mean_t - mean_p)^2 it implies cannot be negative, which bounds sy; the "
      "bound is widened to every triple within 0.005 of the paper's two-digit numbers "
      "(`common/eval/prediction_spread.h`; the identity is checked on the project's own predictions by "
      "`prediction_spread_test`).",
      st.target_std_features, st.target_std_correctors, st.target_std_grace));
  if (!ours_ratio.empty() && !paper_k.empty()) {
    std::string p = fmt::format(
        "A model trained on MSE shrinks its predictions towards the mean, to k = PCC: ours have k / PCC {}. The "
        "paper's triples need k {} at PCC {} (k / PCC {}): predictions spread wider than an MSE-trained model's. An "
        "unbiased MSE-optimal predictor has CCC = 2 PCC^2 / (1 + PCC^2), {} at the paper's PCC, against the paper's "
        "CCC {}. ",
        Range(ours_ratio.lo, ours_ratio.hi), Range(paper_k.lo, paper_k.hi, 3), Range(paper_pcc.lo, paper_pcc.hi),
        Range(paper_ratio.lo, paper_ratio.hi), Range(optimal_ccc.lo, optimal_ccc.hi, 3),
        Range(paper_ccc.lo, paper_ccc.hi));
    if (impossible > 0) {
      p += fmt::format(
          "{} of the paper's {} triples cannot occur at the twin's sy at all, whatever the predictor: they need sy at "
          "most {}. ",
          impossible, triples, Range(impossible_hi.lo, impossible_hi.hi, 3));
    }
    p += fmt::format(
        "So the CCC gap is not a shortfall that more epochs or a larger twin would close: either MANNERS-DB+'s "
        "scores spread less than the twin's (whose per-action mean and std are fitted to real MANNERS-DB; all of the "
        "paper's triples are possible together only for sy at most {:.3f}), or the paper's metrics are not pooled "
        "over the pairs its RMSE is over. Averaged over actions, for one, the sy that counts is each action's own: "
        "{:.3f} on this twin (root mean square), inside {} of the {} ranges, though that averaging lowers the "
        "project's own PCC and CCC (`grace eval scores --json`: per_action_mean). The paper names RMSE, PCC and CCC "
        "without defining them.",
        all_hi.lo, st.target_std_within_action, possible_within_action, triples);
    d.paragraphs.push_back(std::move(p));
  }
  return d;
}

DerivedSection FigureThreeNote(const ReproduceResult& r) {
  DerivedSection d;
  d.title = "Fig. 3, vector C (why the twin reads \"available\")";
  const TwinStatistics& st = r.twin_statistics;
  if (!st.known()) return NotComputed(std::move(d));
  const auto params = data::TwinParameters();
  const int human = static_cast<int>(core::Category::kHumanState);
  const double published = paper::kFigureThree[2].top[0].probability;  // C: human_state busy
  d.paragraphs.push_back(fmt::format(
      "The paper reads vector C as \"people not available\" at {:.2f}, for a scene where, its text says, a person "
      "lies on the sofa. A model that sees only scores can at best say E' = P(available | S) + 0.5 P(neutral | S), "
      "so \"busy\" at {:.2f} needs P(busy | S) - P(available | S) >= {:.2f} among annotations like C. On this twin "
      "{:.1f}% of annotations label human_state busy and {:.1f}% available. Twin annotators name a category only "
      "when the scene's reading of it is salient (|c| >= {:.2f}) and it is one of their {} focus categories, or, "
      "when it is obvious (|c| >= {:.2f}), with probability {:.2f}. Scenes like the paper's C (one person on the "
      "sofa, no music) read at most |c| = {:.2f} on human_state, never salient, and {:.1f}% of their annotations "
      "say busy (label noise). Even a model that knew each scene's reading exactly would say busy with at most {:.2f}. "
      "Vacuuming "
      "and mopping also move alike with human_state on the twin (sensitivity {:.2f} and {:.2f}), so C's vacuuming "
      "2 beside mopping 5 carries no human_state signal there.",
      published, published, 2 * published - 1, 100 * st.human_state_busy, 100 * st.human_state_available,
      params.salient, params.focus_count, params.obvious, params.obvious_mention, st.reading_one_on_sofa_max,
      100 * st.busy_one_on_sofa, st.busy_best_case, data::ConsensusSensitivity(0, human),
      data::ConsensusSensitivity(1, human)));
  d.paragraphs.push_back(
      "So the twin does not support the paper's reading of C: how often annotators name a category, and which "
      "scenes read as busy, are the twin's own choices, which no published figure constrains. It is a prediction "
      "the twin gets wrong, not a calibration miss, and Fig. 3 is not fitted.");
  return d;
}

}  // namespace internal
}  // namespace grace::eval
