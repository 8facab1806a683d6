#include "services/orchestrator/ask_rate.h"

#include <cmath>
#include <limits>
#include <memory>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "services/orchestrator/backend_call.h"

namespace grace::services::orchestrator {

StatusOr<double> AskRateThreshold(std::span<const double> quantiles, double rate) {
  if (!(rate >= 0 && rate <= 1)) return InvalidArgument("ask rate " + std::to_string(rate) + " is not in [0, 1]");
  if (quantiles.size() < 2) return InvalidArgument("ask rate needs at least 2 quantiles of p_uncertain");
  if (rate == 0) return std::numeric_limits<double>::infinity();
  if (rate == 1) return 0.0;
  const double pos = (1 - rate) * static_cast<double>(quantiles.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, quantiles.size() - 1);
  return quantiles[lo] + (pos - static_cast<double>(lo)) * (quantiles[hi] - quantiles[lo]);
}

StatusOr<std::vector<double>> QuantilesFromCalibrationJson(const std::string& calibration_json) {
  nlohmann::json j = nlohmann::json::parse(calibration_json, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgument("gate model info 'calibration' is not a JSON object");
  if (!j.contains("oof_p_uncertain_quantiles")) {
    return NotFound("gate model info 'calibration' has no oof_p_uncertain_quantiles");
  }
  const auto& q = j["oof_p_uncertain_quantiles"];
  if (!q.is_array() || q.size() < 2) return InvalidArgument("calibration.oof_p_uncertain_quantiles is not an array of >= 2");
  std::vector<double> out;
  for (size_t k = 0; k < q.size(); ++k) {
    const double v = q[k].is_number() ? q[k].get<double>() : std::nan("");
    if (!(v >= 0 && v <= 1) || (k > 0 && v < out.back())) {
      return InvalidArgument("calibration.oof_p_uncertain_quantiles[" + std::to_string(k) + "] = " + q[k].dump() +
                             " is not an ascending probability");
    }
    out.push_back(v);
  }
  return out;
}

AskRate::AskRate(double rate, Backends* backends, prometheus::Registry* registry)
    : rate_(rate), backends_(backends) {
  state_->rate = rate;
  if (registry == nullptr) return;
  prometheus::BuildGauge()
      .Name("grace_ask_rate_target")
      .Help("--ask-rate: the share of scenes meant to ask a person")
      .Register(*registry)
      .Add({})
      .Set(rate >= 0 ? rate : std::nan(""));
  state_->threshold_gauge = &prometheus::BuildGauge()
                          .Name("grace_ask_threshold")
                          .Help("p_uncertain threshold --ask-rate took from each gate model's out-of-fold distribution")
                          .Register(*registry);
  fallback_ = &prometheus::BuildCounter()
                   .Name("grace_ask_rate_fallback_total")
                   .Help("Scenes routed by the gate's label because --ask-rate had no threshold for its model yet")
                   .Register(*registry)
                   .Add({});
}

std::optional<double> AskRate::Threshold(const std::string& model_id) {
  if (!enabled()) return std::nullopt;
  {
    std::lock_guard<std::mutex> lock(state_->mu);
    auto it = state_->thresholds.find(model_id);
    if (it != state_->thresholds.end()) return it->second;
  }
  Refresh();
  return std::nullopt;
}

void AskRate::CountFallback() {
  if (fallback_ != nullptr) fallback_->Increment();
}

void AskRate::Refresh() {
  if (!enabled()) return;
  {
    std::lock_guard<std::mutex> lock(state_->mu);
    const auto now = std::chrono::steady_clock::now();
    if (state_->fetching || now - state_->last_fetch < std::chrono::seconds(1)) return;
    state_->fetching = true;
    state_->last_fetch = now;
  }
  auto call = std::make_shared<BackendCall<BackendModelInfo<Backend::kGate>>>();
  Invoke(*backends_, std::chrono::system_clock::now() + std::chrono::seconds(2), std::move(call),
         [state = state_](auto& answered) {
           if (!answered.status.ok()) {
             spdlog::warn("--ask-rate: gate GetModelInfo failed ({}); the gate's label decides until it answers",
                          answered.status.message());
           } else {
             const auto& details = answered.response.details();
             auto it = details.find("calibration");
             state->Learned(answered.response.model_id(),
                     it == details.end() ? StatusOr<std::vector<double>>(NotFound("gate model info has no calibration"))
                                         : QuantilesFromCalibrationJson(it->second));
           }
           std::lock_guard<std::mutex> lock(state->mu);
           state->fetching = false;
         });
}

void AskRate::State::Learned(const std::string& model_id, const StatusOr<std::vector<double>>& quantiles) {
  std::optional<double> threshold;
  if (quantiles.ok()) {
    StatusOr<double> t = AskRateThreshold(*quantiles, rate);
    if (t.ok()) threshold = *t;
  }
  if (threshold) {
    spdlog::info("--ask-rate {}: gate model {} asks at p_uncertain >= {:.4f} (its out-of-fold distribution)", rate,
                 model_id, *threshold);
  } else {
    spdlog::warn("--ask-rate {}: gate model {} has no usable out-of-fold distribution ({}); its scenes follow the "
                 "gate's label (retrain the gate artifact to get calibration.oof_p_uncertain_quantiles)",
                 rate, model_id, quantiles.ok() ? "bad quantiles" : quantiles.status().message());
  }
  std::lock_guard<std::mutex> lock(mu);
  // The ids come from the gate's answers: a gate that reloads forever, or a
  // peer sending made-up ids, must not grow the table or the gauge's labels.
  if (thresholds.count(model_id) == 0 && thresholds.size() >= kMaxGateModels) {
    const auto dropped = thresholds.begin();
    if (threshold_gauge != nullptr) threshold_gauge->Remove(&threshold_gauge->Add({{"gate_model", dropped->first}}));
    thresholds.erase(dropped);
  }
  thresholds[model_id] = threshold;
  if (threshold && threshold_gauge != nullptr) threshold_gauge->Add({{"gate_model", model_id}}).Set(*threshold);
}

}  // namespace grace::services::orchestrator
