// `grace data calibrate`: the twin against real MANNERS-DB and the paper's
// figures, and the two fits whose output is pasted into the twin's tables.
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/data/calibration.h"
#include "common/data/mannersdb.h"
#include "common/data/sim_llm/sim_llm.h"
#include "common/data/stats.h"
#include "common/data/twin.h"
#include "tools/grace/cmd_data.h"

namespace grace::cli {
namespace {

int PrintDisagreementFit(const SynthOptions& o) {
  const std::string real_path = o.real.empty() ? DefaultMannersDbDir() + "/not_normallized.csv" : o.real;
  auto real = data::ReadMannersDbCsv(real_path);
  if (!real.ok()) return DataFail(real.status());
  const data::TwinModelParameters p = data::TwinParameters();
  const data::DisagreementFit fit =
      data::FitDisagreementModel(*real, p.disagreement_ridge_alpha, p.disagreement_log_offset);
  std::cout << fmt::format("// ridge alpha {}, log(var + {}), {} real scenes\n", p.disagreement_ridge_alpha,
                           p.disagreement_log_offset, real->scenes.size());
  std::cout << "constexpr double kDisagreementFeatureMean[kDisagreementFeatureCount] = {\n   ";
  for (size_t j = 0; j < fit.feature_mean.size(); ++j) std::cout << fmt::format(" {:.4f}{}", fit.feature_mean[j], j + 1 < fit.feature_mean.size() ? "," : "");
  std::cout << "};\nconstexpr double kDisagreementCoef[8][kDisagreementFeatureCount] = {\n";
  for (size_t s = 0; s < fit.coefficients.size(); ++s) {
    std::cout << "    {";
    for (size_t j = 0; j < fit.coefficients[s].size(); ++j) {
      std::cout << fmt::format("{}{:+.3f}", j ? ", " : "", fit.coefficients[s][j]);
    }
    std::cout << fmt::format("}},  // {} (intercept {:.3f})\n", data::SlotName(real->kind, static_cast<int>(s)), fit.intercept[s]);
  }
  std::cout << "};\n";
  return 0;
}

// Every check with its name, the twin's value, the target, the bound, whether
// it passed and whether the twin was fitted to it or predicts it.
nlohmann::ordered_json CalibrationJson(const data::TwinCalibration& cal, const std::vector<std::string>& violations) {
  nlohmann::ordered_json j;
  j["synthetic"] = true;
  j["generator_version"] = data::kTwinGeneratorVersion;
  nlohmann::ordered_json checks = nlohmann::ordered_json::array();
  for (const auto& k : cal.checks) {
    checks.push_back({{"name", k.name},
                      {"twin", k.twin},
                      {"target", k.target},
                      {"bound", k.bound},
                      {"passed", k.passed},
                      {"kind", k.kind},
                      {"target_source", k.source}});
  }
  j["checks"] = checks;
  j["slots"] = cal.slot_names;
  j["real_uncertain_share"] = cal.real_uncertain_share;
  j["twin_label_disagreement_correlation"] = cal.twin_label_disagreement_correlation;
  j["real_label_disagreement_correlation"] = cal.real_label_disagreement_correlation;
  for (const auto& l : cal.llm) {
    for (const auto& [name, row] : {std::pair<const char*, const data::LlmRowFit*>{"whole", &l.whole},
                                    {"uncertain", &l.uncertain},
                                    {"certain", &l.certain}}) {
      j["sim_llm"][l.preset][name] = {{"rmse", row->rmse}, {"rmse_std_over_annotations", row->rmse_std},
                                      {"pcc", row->pcc}, {"ccc", row->ccc}, {"pairs", row->pairs}};
    }
  }
  j["violations"] = violations;
  return j;
}

// `grace data calibrate --fit-sim-llm`: the preset table of sim_llm.cc,
// fitted on the twin to Table II's whole row.
int PrintSimLlmFit(const data::Dataset& twin) {
  std::cout << "// fitted on " << twin.source << " (SYNTHETIC), Table II whole-data targets\n";
  for (const auto& p : data::SimLlmPresets()) {
    const data::SimLlmPreset fit = data::FitSimLlmPreset(twin, p);
    const data::LlmRowFit r = data::FitSimLlm(twin, fit).whole;
    std::cout << fmt::format("    {{\"{}\", {:.3f}, {:.3f}, {:.3f}, {:.3f}, {:.2f},  // RMSE {:.3f} PCC {:.3f} CCC {:.3f}\n",
                             p.name, fit.shrink, fit.bias, fit.noise, fit.temperature, fit.action_bias_sd, r.rmse,
                             r.pcc, r.ccc);
  }
  return 0;
}

}  // namespace

int RunCalibrate(const SynthOptions& o, bool json, bool fit, bool fit_llm) {
  if (fit) return PrintDisagreementFit(o);
  auto twin = MakeTwin(o);
  if (!twin.ok()) return DataFail(twin.status());
  if (fit_llm) return PrintSimLlmFit(*twin);
  const std::string real_path = o.real.empty() ? DefaultMannersDbDir() + "/not_normallized.csv" : o.real;
  auto real = data::ReadMannersDbCsv(real_path);
  if (!real.ok()) return DataFail(real.status());
  const auto cal = data::CalibrateTwin(*twin, *real);
  const auto violations = data::CalibrationViolations(cal);
  if (json) {
    std::cout << CalibrationJson(cal, violations).dump(2) << "\n";
  } else {
    std::cout << data::FormatCalibration(cal);
    for (const auto& v : violations) std::cout << "OUT OF BOUNDS: " << v << "\n";
    if (violations.empty()) std::cout << "all calibration checks passed\n";
  }
  return violations.empty() ? 0 : 1;
}

}  // namespace grace::cli
