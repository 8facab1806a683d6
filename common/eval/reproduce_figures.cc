// `grace reproduce`: Fig. 3 (the twin-trained autoencoder's explanations of
// the paper's three score vectors) and the sensitivity study of GRACE's gain
// to how much of a departure an explanation accounts for.
#include <array>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common/core/explanation.h"
#include "common/data/twin.h"
#include "common/eval/corrector_training.h"
#include "common/eval/llm_scores.h"
#include "common/eval/paper_figures.h"
#include "common/eval/reproduce_steps.h"
#include "common/eval/score_cv.h"

namespace grace::eval::internal {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

Status FigureThree(ReproduceResult& r, const data::Dataset& twin, const Budget& b, const ReproduceOptions& o,
                   nlohmann::json& fig) {
  Say(o, "Fig. 3: training the GRACE autoencoder on the twin (gpt-4o) and explaining the three score vectors");
  GRACE_ASSIGN_OR_RETURN(const LlmScores llm, LlmScoresFromPreset(twin, "gpt-4o"));
  TrainAeOptions t;
  t.approach = Approach::kGrace;
  t.train.max_epochs = b.max_epochs;
  GRACE_ASSIGN_OR_RETURN(auto model, TrainCorrector(twin, llm, t));
  nlohmann::json cases = nlohmann::json::array();
  for (const auto& c : paper::kFigureThree) {
    Eigen::MatrixXf in(1, 9);
    for (int s = 0; s < 9; ++s) in(0, s) = static_cast<float>(c.scores[s]);
    const auto out = model->Explain(in);
    std::array<double, core::kCategoryCount> e{};
    for (int k = 0; k < core::kCategoryCount; ++k) e[k] = out.explanations(0, k);
    const auto readings = core::ReadExplanation(e);
    nlohmann::json ours = nlohmann::json::array();
    for (size_t i = 0; i < readings.size() && i < 3; ++i) {
      const auto& spec = core::Categories()[static_cast<int>(readings[i].category)];
      ours.push_back({{"category", spec.key}, {"pole", readings[i].pole},
                      {"reading", readings[i].pole > 0 ? spec.positive : spec.negative},
                      {"probability", readings[i].probability}});
    }
    nlohmann::json published = nlohmann::json::array();
    for (int i = 0; i < 3; ++i) {
      const auto& p = c.top[i];
      GRACE_ASSIGN_OR_RETURN(const core::Category cat, core::ParseCategory(p.category));
      const auto& spec = core::Categories()[static_cast<int>(cat)];
      published.push_back({{"category", p.category}, {"pole", p.pole},
                           {"reading", p.pole > 0 ? spec.positive : spec.negative}, {"probability", p.probability}});
      // The same category and pole's probability in our generated explanation.
      const double v = e[static_cast<int>(cat)];
      const double ours_p = p.pole > 0 ? v : 1 - v;
      Add(r, "Fig. 3 (twin-trained autoencoder, SYNTHETIC)",
          fmt::format("{}: {} {}", c.name, p.category, p.pole > 0 ? spec.positive : spec.negative), p.probability,
          ours_p, "prediction", "ours = the probability our model gives the same pole");
    }
    cases.push_back({{"name", c.name}, {"scores", c.scores}, {"paper", published}, {"ours", ours}});
  }
  fig["fig3"] = cases;
  return Status::Ok();
}

Status Sensitivity(ReproduceResult& r, const data::Dataset& real, const Budget& b, const ReproduceOptions& o) {
  r.default_explained_share = data::DefaultExplainedShareMean();
  std::vector<double> shares = b.shares;
  shares.push_back(kNaN);  // the default
  for (double share : shares) {
    data::TwinOptions t;
    t.seed = o.seed;
    t.scenes_per_robot = b.sensitivity_scenes_per_robot;
    t.explained_share = share;
    const double shown = std::isnan(share) ? r.default_explained_share : share;
    Say(o, fmt::format("sensitivity: explained share {:.2f}{}: twin {} scenes per robot, AE and GRACE (gpt-4o)", shown,
                       std::isnan(share) ? " (default)" : "", t.scenes_per_robot));
    GRACE_ASSIGN_OR_RETURN(const data::Dataset twin, data::GenerateTwin(real, t));
    GRACE_ASSIGN_OR_RETURN(const LlmScores llm, LlmScoresFromPreset(twin, "gpt-4o"));
    const auto res = EvaluateApproaches(twin, {{Approach::kAe, &llm}, {Approach::kGrace, &llm}}, ScoreOptions(b, 0),
                                        o.threads);
    for (const auto& x : res) {
      if (!x.ok()) return x.status();
    }
    r.sensitivity.push_back({shown, res[0]->scores.rmse, res[1]->scores.rmse});
  }
  std::sort(r.sensitivity.begin(), r.sensitivity.end(),
            [](const SensitivityPoint& a, const SensitivityPoint& c) { return a.explained_share < c.explained_share; });
  // Smallest share at which the gain reaches the paper's lower end, by
  // linear interpolation between measured points.
  for (size_t i = 0; i < r.sensitivity.size(); ++i) {
    if (r.sensitivity[i].gain() >= paper::kGraceGainLow) {
      if (i == 0) {
        r.share_for_paper_gain = r.sensitivity[0].explained_share;
      } else {
        const auto& lo = r.sensitivity[i - 1];
        const auto& hi = r.sensitivity[i];
        const double t = (paper::kGraceGainLow - lo.gain()) / (hi.gain() - lo.gain());
        r.share_for_paper_gain = lo.explained_share + t * (hi.explained_share - lo.explained_share);
      }
      break;
    }
  }
  if (r.share_for_paper_gain >= 0) {
    r.conclusion = fmt::format(
        "On the SYNTHETIC twin, the paper's gain (GRACE {:.2f}-{:.2f} RMSE below AE) needs explanations that account "
        "for at least {:.0f}% of annotators' departures from the consensus; the twin's default is {:.0f}%.",
        paper::kGraceGainLow, paper::kGraceGainHigh, 100 * r.share_for_paper_gain, 100 * r.default_explained_share);
  } else {
    double best = 0;
    for (const auto& p : r.sensitivity) best = std::max(best, p.gain());
    r.conclusion = fmt::format(
        "On the SYNTHETIC twin, no measured share reaches the paper's gain ({:.2f}-{:.2f} RMSE): the largest gain is "
        "{:.3f} at {:.0f}% explained; the twin's default is {:.0f}%. The paper's gain needs explanations that account "
        "for more than {:.0f}% of departures (or a twin whose departures are larger than the rounding and clamping "
        "to 1..5 let through).",
        paper::kGraceGainLow, paper::kGraceGainHigh, best, 100 * r.sensitivity.back().explained_share,
        100 * r.default_explained_share, 100 * r.sensitivity.back().explained_share);
  }
  nlohmann::json pts = nlohmann::json::array();
  for (const auto& p : r.sensitivity) {
    pts.push_back({{"share", p.explained_share}, {"ae_rmse", p.ae_rmse}, {"grace_rmse", p.grace_rmse}, {"gain", p.gain()}});
  }
  r.figures["sensitivity"] = {{"points", pts},
                              {"default_share", r.default_explained_share},
                              {"paper_gain_low", paper::kGraceGainLow},
                              {"paper_gain_high", paper::kGraceGainHigh},
                              {"share_for_paper_gain", r.share_for_paper_gain}};
  return Status::Ok();
}

}  // namespace grace::eval::internal
