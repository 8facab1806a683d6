#include "common/eval/calibration_eval.h"

#include "common/data/splits.h"
#include "common/eval/classification_metrics.h"

namespace grace::eval {

StatusOr<std::vector<CalibrationRow>> CompareCalibrations(std::span<const double> p, std::span<const int> y,
                                                          int folds, uint64_t seed) {
  if (p.size() != y.size()) return InvalidArgument("calibration comparison: probabilities and labels differ in length");
  const std::vector<data::Fold> split = data::StratifiedKFold(y, folds, seed);
  if (static_cast<int>(split.size()) != folds) {
    return InvalidArgument("calibration comparison: cannot make " + std::to_string(folds) + " stratified folds of " +
                           std::to_string(y.size()) + " predictions");
  }
  std::vector<CalibrationRow> rows;
  for (ml::CalibrationMethod m :
       {ml::CalibrationMethod::kNone, ml::CalibrationMethod::kPlatt, ml::CalibrationMethod::kIsotonic}) {
    std::vector<double> calibrated(p.size());
    for (const data::Fold& f : split) {
      std::vector<double> pt;
      std::vector<int> yt;
      for (int i : f.train) {
        pt.push_back(p[i]);
        yt.push_back(y[i]);
      }
      GRACE_ASSIGN_OR_RETURN(ml::Calibrator c, ml::FitCalibrator(m, pt, yt));
      for (int i : f.test) calibrated[i] = c.Apply(p[i]);
    }
    rows.push_back({m, BrierScore(calibrated, y), ExpectedCalibrationError(calibrated, y)});
  }
  return rows;
}

StatusOr<std::vector<CalibrationRow>> CompareCalibrations(const NestedCvResult& cv, std::span<const int> y,
                                                          uint64_t seed) {
  std::vector<double> p(y.size(), -1.0);
  for (const OuterFoldResult& o : cv.outer) {
    if (o.test_probability.size() != o.fold.test.size()) {
      return Internal("nested CV outer fold lacks its test probabilities");
    }
    for (size_t i = 0; i < o.fold.test.size(); ++i) p[static_cast<size_t>(o.fold.test[i])] = o.test_probability[i];
  }
  for (size_t i = 0; i < p.size(); ++i) {
    if (p[i] < 0) return Internal("row " + std::to_string(i) + " is in no outer test fold");
  }
  return CompareCalibrations(p, y, 5, seed);
}

nlohmann::json CalibrationRowsJson(std::span<const CalibrationRow> rows) {
  nlohmann::json j = nlohmann::json::object();
  for (const CalibrationRow& r : rows) {
    j[std::string(ml::CalibrationMethodName(r.method))] = {{"brier", r.brier}, {"ece", r.ece}};
  }
  return j;
}

}  // namespace grace::eval
