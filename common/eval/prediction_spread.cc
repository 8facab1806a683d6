#include "common/eval/prediction_spread.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "common/eval/regression_metrics.h"

namespace grace::eval {
namespace {

Status CheckTriple(double rmse, double pcc, double ccc) {
  if (!(rmse > 0) || !std::isfinite(rmse)) return InvalidArgument(fmt::format("rmse: {} is not positive", rmse));
  if (!(pcc > 0 && pcc <= 1)) return InvalidArgument(fmt::format("pcc: {} is not in (0, 1]", pcc));
  if (!(ccc > 0 && ccc < 1)) return InvalidArgument(fmt::format("ccc: {} is not in (0, 1)", ccc));
  if (ccc > pcc) return InvalidArgument(fmt::format("ccc: {} is above pcc {} (|CCC| <= |PCC| for any data)", ccc, pcc));
  return Status::Ok();
}

// sy^2 at the two ends: RMSE^2 / (2 (1 - CCC)) * (1 -+ sqrt(1 - (CCC / PCC)^2)).
StdRange ExactRange(double rmse, double pcc, double ccc) {
  const double scale = rmse * rmse / (2 * (1 - ccc));
  const double root = std::sqrt(std::max(0.0, 1 - (ccc / pcc) * (ccc / pcc)));
  return {std::sqrt(scale * (1 - root)), std::sqrt(scale * (1 + root))};
}

}  // namespace

StatusOr<TripleSpread> SpreadFromTriple(double rmse, double pcc, double ccc, double sy) {
  GRACE_RETURN_IF_ERROR(CheckTriple(rmse, pcc, ccc));
  if (!(sy > 0) || !std::isfinite(sy)) return InvalidArgument(fmt::format("sy: {} is not positive", sy));
  TripleSpread s;
  s.sy_sp = ccc * rmse * rmse / (2 * pcc * (1 - ccc));
  s.sp = s.sy_sp / sy;
  s.k = s.sp / sy;
  s.offset2 = rmse * rmse - sy * sy - s.sp * s.sp + 2 * pcc * s.sy_sp;
  return s;
}

StatusOr<StdRange> PossibleTargetStd(double rmse, double pcc, double ccc, double half_unit) {
  if (!(half_unit >= 0)) return InvalidArgument(fmt::format("half_unit: {} is negative", half_unit));
  GRACE_RETURN_IF_ERROR(CheckTriple(rmse, pcc, ccc));
  StdRange out = ExactRange(rmse, pcc, ccc);
  if (half_unit == 0) return out;
  // The ends grow with RMSE and PCC (corners suffice) but not monotonically
  // with CCC, so CCC is stepped through its interval.
  constexpr int kCccSteps = 20;
  for (double dr : {-half_unit, half_unit}) {
    for (double dp : {-half_unit, half_unit}) {
      for (int i = 0; i <= kCccSteps; ++i) {
        const double c = ccc - half_unit + 2 * half_unit * i / kCccSteps;
        // Triples of the box that no data can give (CCC above PCC, say)
        // take no part.
        if (!CheckTriple(rmse + dr, pcc + dp, c).ok()) continue;
        const StdRange e = ExactRange(rmse + dr, pcc + dp, c);
        out.lo = std::min(out.lo, e.lo);
        out.hi = std::max(out.hi, e.hi);
      }
    }
  }
  return out;
}

double PooledScoreStd(const data::Dataset& dataset, std::span<const int> annotations) {
  std::vector<double> v;
  v.reserve(annotations.size() * static_cast<size_t>(dataset.slot_count()));
  for (int a : annotations) {
    for (int s = 0; s < dataset.slot_count(); ++s) v.push_back(dataset.annotations[a].scores[s]);
  }
  return StdDev(v);
}

double WithinActionScoreStd(const data::Dataset& dataset, std::span<const int> annotations) {
  const int slots = dataset.slot_count();
  if (annotations.empty() || slots == 0) return 0.0;
  double sum_var = 0;
  std::vector<double> v(annotations.size());
  for (int s = 0; s < slots; ++s) {
    for (size_t i = 0; i < annotations.size(); ++i) v[i] = dataset.annotations[annotations[i]].scores[s];
    const double sd = StdDev(v);
    sum_var += sd * sd;
  }
  return std::sqrt(sum_var / slots);
}

}  // namespace grace::eval
