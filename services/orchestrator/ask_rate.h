// --ask-rate R (issue 14, point 3): instead of the gate's own label (the
// paper's rule), a scene asks when its calibrated p_uncertain is at least
// the threshold that about a fraction R of scenes reach. The threshold is
// the 1 - R quantile of the gate artifact's out-of-fold P(uncertain)
// (calibration.oof_p_uncertain_quantiles), which the orchestrator reads
// from the gate's GetModelInfo, once per gate model id. Until it knows a
// model's threshold (the first calls after start or a reload, or an
// artifact without the field) the gate's label decides, and
// grace_ask_rate_fallback_total counts those scenes.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>

#include "common/core/status.h"
#include "services/orchestrator/backends.h"

namespace grace::services::orchestrator {

// The p_uncertain threshold at which about `rate` of scenes drawn from the
// distribution (its quantiles at evenly spaced levels 0..1, ascending) have
// p >= threshold: the 1 - rate quantile, linear between the levels. rate 0:
// +infinity (nobody asks); rate 1: 0 (everybody). INVALID_ARGUMENT for a
// rate outside [0, 1] or fewer than 2 quantiles.
StatusOr<double> AskRateThreshold(std::span<const double> quantiles, double rate);

// The quantiles from a gate's GetModelInfo details value "calibration" (the
// artifact's field as JSON text). NOT_FOUND when the field or its
// quantiles are missing, INVALID_ARGUMENT when they are malformed.
StatusOr<std::vector<double>> QuantilesFromCalibrationJson(const std::string& calibration_json);

class AskRate {
 public:
  // backends must outlive this; registry may be null. A negative rate is
  // off (the gate's label decides; grace_ask_rate_target is NaN), so the
  // metrics exist whether or not the flag is set.
  AskRate(double rate, Backends* backends, prometheus::Registry* registry);

  bool enabled() const { return rate_ >= 0; }
  double rate() const { return rate_; }
  // The threshold for scenes the gate model `model_id` classified, or
  // nullopt while it is not known (a GetModelInfo is then started, at most
  // one at a time and one a second).
  std::optional<double> Threshold(const std::string& model_id);
  // Counts a scene the gate's label decided because the threshold was unknown.
  void CountFallback();
  // Starts a GetModelInfo to the gate (asynchronous).
  void Refresh();

 private:
  // Shared with the GetModelInfo callback, which may outlive this object
  // while the backends drain at shutdown.
  // Gate models whose threshold is kept (a served model and the ones before
  // a few reloads); a model dropped is asked for again if it answers again.
  static constexpr size_t kMaxGateModels = 8;
  struct State {
    double rate = 0;
    std::mutex mu;
    // model id -> threshold; nullopt: the model has no usable distribution.
    std::map<std::string, std::optional<double>> thresholds;
    bool fetching = false;
    std::chrono::steady_clock::time_point last_fetch{};
    prometheus::Family<prometheus::Gauge>* threshold_gauge = nullptr;
    void Learned(const std::string& model_id, const StatusOr<std::vector<double>>& quantiles);
  };

  const double rate_;
  Backends* backends_;
  std::shared_ptr<State> state_ = std::make_shared<State>();
  prometheus::Counter* fallback_ = nullptr;
};

}  // namespace grace::services::orchestrator
