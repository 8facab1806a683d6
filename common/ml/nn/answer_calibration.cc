#include "common/ml/nn/answer_calibration.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace grace::ml {

const char* AnswerCalibrationMethodName(AnswerCalibrationMethod m) {
  switch (m) {
    case AnswerCalibrationMethod::kHead: return "head";
    case AnswerCalibrationMethod::kTemperature: return "temperature";
    case AnswerCalibrationMethod::kThreeWay: return "three_way";
  }
  return "head";
}

double HeadLogit(double head) {
  const double p = std::clamp(head, 1e-4, 1 - 1e-4);
  return std::log(p / (1 - p));
}

namespace {

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

std::array<double, 3> Features(double head) {
  const double z = HeadLogit(head);
  return {1.0, z, std::abs(z)};
}

double Dot(const std::array<double, 3>& w, const std::array<double, 3>& x) {
  return w[0] * x[0] + w[1] * x[1] + w[2] * x[2];
}

// Softmax of (eta_pos, eta_neg, 0), stable.
AnswerProbabilities ThreeWay(double eta_pos, double eta_neg) {
  const double m = std::max({eta_pos, eta_neg, 0.0});
  const double ep = std::exp(eta_pos - m), en = std::exp(eta_neg - m), e0 = std::exp(-m);
  const double sum = ep + en + e0;
  return {ep / sum, en / sum, e0 / sum};
}

}  // namespace

AnswerProbabilities AnswerCalibration::Probabilities(int category, double head, double min_probability) const {
  switch (method) {
    case AnswerCalibrationMethod::kThreeWay: {
      const auto x = Features(head);
      const auto c = static_cast<size_t>(std::clamp(category, 0, core::kCategoryCount - 1));
      return ThreeWay(Dot(w_positive[c], x), Dot(w_negative[c], x));
    }
    case AnswerCalibrationMethod::kTemperature: {
      const double p = std::clamp(Sigmoid(HeadLogit(head) / temperature), min_probability, 1 - min_probability);
      return {p, 1 - p, 0.0};
    }
    case AnswerCalibrationMethod::kHead: break;
  }
  const double p = std::clamp(head, min_probability, 1 - min_probability);
  return {p, 1 - p, 0.0};
}

nlohmann::json AnswerCalibration::ToJson() const {
  nlohmann::json j = {{"method", AnswerCalibrationMethodName(method)}, {"samples", samples}};
  if (method == AnswerCalibrationMethod::kTemperature) j["temperature"] = temperature;
  if (method == AnswerCalibrationMethod::kThreeWay) {
    j["features"] = {"1", "z", "|z|"};
    nlohmann::json pos = nlohmann::json::array(), neg = nlohmann::json::array();
    for (int c = 0; c < core::kCategoryCount; ++c) {
      pos.push_back(w_positive[static_cast<size_t>(c)]);
      neg.push_back(w_negative[static_cast<size_t>(c)]);
    }
    j["w_positive"] = pos;
    j["w_negative"] = neg;
  }
  return j;
}

StatusOr<AnswerCalibration> AnswerCalibration::FromJson(const nlohmann::json& j) {
  if (!j.is_object()) return DataLoss("answer_calibration: not an object");
  AnswerCalibration a;
  const auto method = j.find("method");
  if (method == j.end() || !method->is_string()) return DataLoss("answer_calibration.method: missing or not a string");
  const std::string m = method->get<std::string>();
  if (m == "head") {
    a.method = AnswerCalibrationMethod::kHead;
  } else if (m == "temperature") {
    a.method = AnswerCalibrationMethod::kTemperature;
  } else if (m == "three_way") {
    a.method = AnswerCalibrationMethod::kThreeWay;
  } else {
    return DataLoss("answer_calibration.method: unknown value \"" + m + "\" (head, temperature, three_way)");
  }
  if (const auto s = j.find("samples"); s != j.end() && s->is_number_integer()) a.samples = s->get<int>();
  if (a.method == AnswerCalibrationMethod::kTemperature) {
    const auto t = j.find("temperature");
    if (t == j.end() || !t->is_number() || !std::isfinite(t->get<double>()) || t->get<double>() <= 0)
      return DataLoss("answer_calibration.temperature: missing or not a positive number");
    a.temperature = t->get<double>();
  }
  if (a.method == AnswerCalibrationMethod::kThreeWay) {
    for (const char* key : {"w_positive", "w_negative"}) {
      const auto w = j.find(key);
      if (w == j.end() || !w->is_array() || w->size() != core::kCategoryCount)
        return DataLoss(std::string("answer_calibration.") + key + ": missing or not 7 rows");
      auto& into = std::string(key) == "w_positive" ? a.w_positive : a.w_negative;
      for (size_t c = 0; c < core::kCategoryCount; ++c) {
        const auto& row = (*w)[c];
        if (!row.is_array() || row.size() != 3)
          return DataLoss(std::string("answer_calibration.") + key + "[" + std::to_string(c) + "]: not 3 numbers");
        for (size_t f = 0; f < 3; ++f) {
          if (!row[f].is_number() || !std::isfinite(row[f].get<double>()))
            return DataLoss(std::string("answer_calibration.") + key + "[" + std::to_string(c) + "][" +
                            std::to_string(f) + "]: not a finite number");
          into[c][f] = row[f].get<double>();
        }
      }
    }
  }
  return a;
}

StatusOr<AnswerCalibration> FitTemperature(std::span<const AnswerSample> samples) {
  std::vector<std::pair<double, double>> zy;  // (z, 1 if +1)
  for (const auto& s : samples) {
    if (s.answer != 0) zy.emplace_back(HeadLogit(s.head), s.answer > 0 ? 1.0 : 0.0);
  }
  if (zy.size() < 10)
    return FailedPrecondition("answer temperature: " + std::to_string(zy.size()) + " pole answers, need 10");
  // Newton on a = 1 / T for the convex log-loss of sigmoid(a z), from a = 1.
  double a = 1.0;
  for (int it = 0; it < 100; ++it) {
    double g = 0, h = 0;
    for (const auto& [z, y] : zy) {
      const double p = Sigmoid(a * z);
      g += (p - y) * z;
      h += p * (1 - p) * z * z;
    }
    if (h <= 1e-12) break;
    const double step = g / h;
    a -= std::clamp(step, -10.0, a / 2);  // a step of at most a/2 down keeps a > 0
    if (std::abs(step) < 1e-10) break;
  }
  if (!(a > 1e-6) || !std::isfinite(a))
    return FailedPrecondition("answer temperature: the fit reverses the head (1/T = " + std::to_string(a) + ")");
  AnswerCalibration c;
  c.method = AnswerCalibrationMethod::kTemperature;
  c.temperature = 1.0 / a;
  c.samples = static_cast<int>(zy.size());
  return c;
}

StatusOr<AnswerCalibration> FitThreeWay(std::span<const AnswerSample> samples, double l2) {
  AnswerCalibration out;
  out.method = AnswerCalibrationMethod::kThreeWay;
  for (int c = 0; c < core::kCategoryCount; ++c) {
    std::vector<std::pair<std::array<double, 3>, int>> data;
    for (const auto& s : samples) {
      if (s.category == c) data.emplace_back(Features(s.head), s.answer);
    }
    if (data.size() < 20)
      return FailedPrecondition("answer three-way fit: category " + std::string(core::Categories()[c].key) + " has " +
                                std::to_string(data.size()) + " samples, need 20");
    // theta = (w_pos, w_neg); start from the outcome shares (intercepts only).
    double n_pos = 0.5, n_neg = 0.5, n_0 = 0.5;  // add-half smoothing: no infinite intercept
    for (const auto& [x, y] : data) (y > 0 ? n_pos : y < 0 ? n_neg : n_0) += 1;
    Eigen::VectorXd theta = Eigen::VectorXd::Zero(6);
    theta(0) = std::log(n_pos / n_0);
    theta(3) = std::log(n_neg / n_0);
    auto objective = [&](const Eigen::VectorXd& t) {
      double ll = 0;
      for (const auto& [x, y] : data) {
        const double ep = t(0) * x[0] + t(1) * x[1] + t(2) * x[2];
        const double en = t(3) * x[0] + t(4) * x[1] + t(5) * x[2];
        const AnswerProbabilities p = ThreeWay(ep, en);
        ll += std::log(std::max(y > 0 ? p.positive : y < 0 ? p.negative : p.neither, 1e-300));
      }
      // The intercepts (0 and 3) are not penalised.
      return -ll + 0.5 * l2 * (t(1) * t(1) + t(2) * t(2) + t(4) * t(4) + t(5) * t(5));
    };
    double f = objective(theta);
    for (int it = 0; it < 50; ++it) {
      Eigen::VectorXd g = Eigen::VectorXd::Zero(6);
      Eigen::MatrixXd h = Eigen::MatrixXd::Zero(6, 6);
      for (const auto& [x, y] : data) {
        const Eigen::Vector3d xv(x[0], x[1], x[2]);
        const double ep = theta.segment<3>(0).dot(xv), en = theta.segment<3>(3).dot(xv);
        const AnswerProbabilities p = ThreeWay(ep, en);
        g.segment<3>(0) += (p.positive - (y > 0 ? 1.0 : 0.0)) * xv;
        g.segment<3>(3) += (p.negative - (y < 0 ? 1.0 : 0.0)) * xv;
        const Eigen::Matrix3d xx = xv * xv.transpose();
        h.block<3, 3>(0, 0) += p.positive * (1 - p.positive) * xx;
        h.block<3, 3>(3, 3) += p.negative * (1 - p.negative) * xx;
        h.block<3, 3>(0, 3) -= p.positive * p.negative * xx;
        h.block<3, 3>(3, 0) -= p.positive * p.negative * xx;
      }
      for (int k : {1, 2, 4, 5}) {
        g(k) += l2 * theta(k);
        h(k, k) += l2;
      }
      const Eigen::VectorXd step = h.ldlt().solve(g);
      if (!step.allFinite()) break;
      // Step halving keeps every iteration an improvement.
      double scale = 1.0;
      bool improved = false;
      for (int half = 0; half < 30; ++half, scale /= 2) {
        const Eigen::VectorXd next = theta - scale * step;
        const double fn = objective(next);
        if (fn <= f) {
          improved = f - fn > 1e-12 * std::max(1.0, std::abs(f));
          theta = next;
          f = fn;
          break;
        }
      }
      if (!improved) break;
    }
    for (size_t k = 0; k < 3; ++k) {
      out.w_positive[static_cast<size_t>(c)][k] = theta(static_cast<Eigen::Index>(k));
      out.w_negative[static_cast<size_t>(c)][k] = theta(static_cast<Eigen::Index>(3 + k));
    }
    out.samples += static_cast<int>(data.size());
  }
  return out;
}

nlohmann::json AnswerReliability(const AnswerCalibration& cal, std::span<const AnswerSample> samples, int bins) {
  struct Bin {
    double n = 0, pred = 0, observed = 0;
  };
  std::vector<Bin> binary(static_cast<size_t>(bins)), neither(static_cast<size_t>(bins));
  auto bin_of = [&](double p) { return static_cast<size_t>(std::clamp(static_cast<int>(p * bins), 0, bins - 1)); };
  double brier = 0, n_pole = 0;
  for (const auto& s : samples) {
    const AnswerProbabilities p = cal.Probabilities(s.category, s.head);
    const double pos = s.answer > 0 ? 1 : 0, neg = s.answer < 0 ? 1 : 0, zero = s.answer == 0 ? 1 : 0;
    brier += (p.positive - pos) * (p.positive - pos) + (p.negative - neg) * (p.negative - neg) +
             (p.neither - zero) * (p.neither - zero);
    Bin& nb = neither[bin_of(p.neither)];
    nb.n += 1;
    nb.pred += p.neither;
    nb.observed += zero;
    if (s.answer != 0) {
      const double q = p.positive + p.negative > 0 ? p.positive / (p.positive + p.negative) : 0.5;
      Bin& b = binary[bin_of(q)];
      b.n += 1;
      b.pred += q;
      b.observed += pos;
      n_pole += 1;
    }
  }
  auto table = [&](const std::vector<Bin>& v, double total, const char* observed_key) {
    nlohmann::json rows = nlohmann::json::array();
    double ece = 0;
    for (int b = 0; b < bins; ++b) {
      const Bin& x = v[static_cast<size_t>(b)];
      if (x.n == 0) continue;
      const double pred = x.pred / x.n, obs = x.observed / x.n;
      ece += x.n / total * std::abs(pred - obs);
      rows.push_back({{"bin", {static_cast<double>(b) / bins, static_cast<double>(b + 1) / bins}},
                      {"n", static_cast<int>(x.n)},
                      {"mean_predicted", pred},
                      {observed_key, obs}});
    }
    return nlohmann::json{{"ece", total > 0 ? ece : 0.0}, {"n", static_cast<int>(total)}, {"bins", rows}};
  };
  const double n = static_cast<double>(samples.size());
  return {{"method", AnswerCalibrationMethodName(cal.method)},
          {"binary", table(binary, n_pole, "observed_share_positive")},
          {"neither", table(neither, n, "observed_share_neither")},
          {"brier3", n > 0 ? brier / n : 0.0}};
}

}  // namespace grace::ml
