#include "common/ml/gate/calibration.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace grace::ml {
namespace {

// logit of a probability kept 1e-12 away from 0 and 1, so a raw 0 or 1
// (KNN, RF) maps to a finite score.
double Logit(double p) {
  const double q = std::clamp(p, 1e-12, 1 - 1e-12);
  return std::log(q / (1 - q));
}

double Sigmoid(double z) { return z >= 0 ? 1 / (1 + std::exp(-z)) : std::exp(z) / (1 + std::exp(z)); }

Status CheckInput(std::span<const double> p, std::span<const int> y) {
  if (p.size() != y.size()) {
    return InvalidArgument("calibration: " + std::to_string(p.size()) + " probabilities but " +
                           std::to_string(y.size()) + " labels");
  }
  int positives = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    if (!(p[i] >= 0 && p[i] <= 1)) {
      return InvalidArgument("calibration: probability[" + std::to_string(i) + "] = " + std::to_string(p[i]) +
                             " is not in [0, 1]");
    }
    if (y[i] != 0 && y[i] != 1) {
      return InvalidArgument("calibration: label[" + std::to_string(i) + "] = " + std::to_string(y[i]) +
                             " is not 0 or 1");
    }
    positives += y[i];
  }
  if (positives == 0 || positives == static_cast<int>(y.size())) {
    return InvalidArgument("calibration needs both classes among its " + std::to_string(y.size()) + " labels");
  }
  return Status::Ok();
}

// Maximum-likelihood logistic regression on one feature, by Newton's method
// with step halving (2 parameters: the Hessian is 2x2). Platt's target
// smoothing is left out so the fit is the plain MLE the tests can check.
Calibrator FitPlatt(std::span<const double> p, std::span<const int> y) {
  std::vector<double> z(p.size());
  for (size_t i = 0; i < p.size(); ++i) z[i] = Logit(p[i]);
  auto loss = [&](double a, double b) {
    double l = 0;
    for (size_t i = 0; i < z.size(); ++i) {
      const double t = a * z[i] + b;
      // log(1 + e^t) - y t, stable for large |t|
      l += (t > 0 ? t + std::log1p(std::exp(-t)) : std::log1p(std::exp(t))) - y[i] * t;
    }
    return l;
  };
  double a = 1, b = 0, current = loss(a, b);
  for (int iter = 0; iter < 100; ++iter) {
    double ga = 0, gb = 0, haa = 0, hab = 0, hbb = 0;
    for (size_t i = 0; i < z.size(); ++i) {
      const double q = Sigmoid(a * z[i] + b);
      const double r = q - y[i], w = q * (1 - q);
      ga += r * z[i];
      gb += r;
      haa += w * z[i] * z[i];
      hab += w * z[i];
      hbb += w;
    }
    haa += 1e-12;
    hbb += 1e-12;
    const double det = haa * hbb - hab * hab;
    if (!(det > 0)) break;
    const double da = (hbb * ga - hab * gb) / det, db = (haa * gb - hab * ga) / det;
    double step = 1;
    bool improved = false;
    for (int h = 0; h < 30; ++h, step /= 2) {
      const double next = loss(a - step * da, b - step * db);
      if (next <= current) {
        a -= step * da;
        b -= step * db;
        improved = current - next > 1e-12 * std::max(1.0, current);
        current = next;
        break;
      }
    }
    if (!improved) break;
  }
  Calibrator c;
  c.method = CalibrationMethod::kPlatt;
  c.a = a;
  c.b = b;
  return c;
}

Calibrator FitIsotonic(std::span<const double> p, std::span<const int> y) {
  std::vector<int> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return p[i] < p[j]; });
  struct Block {
    double sum_x = 0, sum_y = 0, n = 0;
  };
  std::vector<Block> blocks;
  for (size_t k = 0; k < order.size(); ++k) {
    const int i = order[k];
    // Equal raw values start in one block: the map must be a function of p.
    if (!blocks.empty() && k > 0 && p[order[k - 1]] == p[i]) {
      blocks.back().sum_x += p[i];
      blocks.back().sum_y += y[i];
      blocks.back().n += 1;
    } else {
      blocks.push_back({p[i], static_cast<double>(y[i]), 1});
    }
    // Pool while the last block's mean label is not above the one before.
    while (blocks.size() >= 2) {
      const Block& last = blocks[blocks.size() - 1];
      const Block& prev = blocks[blocks.size() - 2];
      if (prev.sum_y / prev.n < last.sum_y / last.n) break;
      Block merged{prev.sum_x + last.sum_x, prev.sum_y + last.sum_y, prev.n + last.n};
      blocks.pop_back();
      blocks.back() = merged;
    }
  }
  Calibrator c;
  c.method = CalibrationMethod::kIsotonic;
  for (const Block& b : blocks) {
    c.knot_x.push_back(b.sum_x / b.n);
    c.knot_y.push_back(b.sum_y / b.n);
  }
  return c;
}

}  // namespace

std::string_view CalibrationMethodName(CalibrationMethod m) {
  switch (m) {
    case CalibrationMethod::kNone:
      return "none";
    case CalibrationMethod::kPlatt:
      return "platt";
    case CalibrationMethod::kIsotonic:
      return "isotonic";
  }
  return "none";
}

StatusOr<CalibrationMethod> ParseCalibrationMethod(std::string_view name) {
  for (CalibrationMethod m : {CalibrationMethod::kNone, CalibrationMethod::kPlatt, CalibrationMethod::kIsotonic}) {
    if (name == CalibrationMethodName(m)) return m;
  }
  return InvalidArgument("calibration method '" + std::string(name) + "' is unknown (none, platt, isotonic)");
}

double Calibrator::Apply(double p) const {
  switch (method) {
    case CalibrationMethod::kNone:
      return p;
    case CalibrationMethod::kPlatt:
      return Sigmoid(a * Logit(p) + b);
    case CalibrationMethod::kIsotonic: {
      // NaN stays NaN, so the gate service refuses it (fail closed) instead
      // of mapping it to the lowest, most certain value.
      if (knot_x.empty() || std::isnan(p)) return p;
      if (p <= knot_x.front()) return knot_y.front();
      if (p >= knot_x.back()) return knot_y.back();
      const size_t hi = static_cast<size_t>(std::upper_bound(knot_x.begin(), knot_x.end(), p) - knot_x.begin());
      const size_t lo = hi - 1;
      const double t = (p - knot_x[lo]) / (knot_x[hi] - knot_x[lo]);
      return knot_y[lo] + t * (knot_y[hi] - knot_y[lo]);
    }
  }
  return p;
}

nlohmann::json Calibrator::ToJson() const {
  nlohmann::json params = nlohmann::json::object();
  if (method == CalibrationMethod::kPlatt) params = {{"a", a}, {"b", b}};
  if (method == CalibrationMethod::kIsotonic) params = {{"x", knot_x}, {"y", knot_y}};
  return {{"method", std::string(CalibrationMethodName(method))}, {"params", params}};
}

StatusOr<Calibrator> Calibrator::FromJson(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("method") || !j["method"].is_string()) {
    return InvalidArgument("calibration.method is missing or not a string");
  }
  GRACE_ASSIGN_OR_RETURN(CalibrationMethod m, ParseCalibrationMethod(j["method"].get<std::string>()));
  Calibrator c;
  c.method = m;
  const nlohmann::json params = j.value("params", nlohmann::json::object());
  auto number = [&](const char* key, double* out) -> Status {
    if (!params.contains(key) || !params[key].is_number() || !std::isfinite(params[key].get<double>())) {
      return InvalidArgument(std::string("calibration.params.") + key + " is missing or not a finite number");
    }
    *out = params[key].get<double>();
    return Status::Ok();
  };
  if (m == CalibrationMethod::kPlatt) {
    GRACE_RETURN_IF_ERROR(number("a", &c.a));
    GRACE_RETURN_IF_ERROR(number("b", &c.b));
    if (!(c.a > 0)) {
      return InvalidArgument("calibration.params.a = " + std::to_string(c.a) +
                             " must be > 0: a Platt map that falls reverses the model's order (retrain the gate "
                             "with this build, which serves the raw probability then)");
    }
  } else if (m == CalibrationMethod::kIsotonic) {
    if (!params.contains("x") || !params.contains("y") || !params["x"].is_array() || !params["y"].is_array() ||
        params["x"].size() != params["y"].size() || params["x"].empty()) {
      return InvalidArgument("calibration.params.x and .y must be non-empty arrays of one length");
    }
    for (size_t k = 0; k < params["x"].size(); ++k) {
      const auto& xv = params["x"][k];
      const auto& yv = params["y"][k];
      if (!xv.is_number() || !yv.is_number()) {
        return InvalidArgument("calibration.params knot " + std::to_string(k) + " is not a number");
      }
      const double x = xv.get<double>(), y = yv.get<double>();
      if (!(x >= 0 && x <= 1 && y >= 0 && y <= 1) ||
          (k > 0 && !(x > c.knot_x.back() && y >= c.knot_y.back()))) {
        return InvalidArgument("calibration.params knot " + std::to_string(k) + " (" + std::to_string(x) + ", " +
                               std::to_string(y) + ") is outside [0, 1] or out of order");
      }
      c.knot_x.push_back(x);
      c.knot_y.push_back(y);
    }
  }
  return c;
}

StatusOr<Calibrator> FitCalibrator(CalibrationMethod method, std::span<const double> p, std::span<const int> y) {
  GRACE_RETURN_IF_ERROR(CheckInput(p, y));
  switch (method) {
    case CalibrationMethod::kNone:
      return Calibrator{};
    case CalibrationMethod::kPlatt: {
      // A slope that is not positive means the out-of-fold probabilities
      // rank scenes the wrong way round (a gate no better than chance on
      // data it did not see). Applying it would reverse the model's own
      // order: a scene labelled uncertain would get a lower P(uncertain)
      // than one labelled certain (seen on a 450-scene twin: a = -1.92). The
      // raw probability is served instead; CalibrationJson says so.
      Calibrator c = FitPlatt(p, y);
      if (!(c.a > 0)) return Calibrator{};
      return c;
    }
    case CalibrationMethod::kIsotonic:
      return FitIsotonic(p, y);
  }
  return Calibrator{};
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

}  // namespace grace::ml
