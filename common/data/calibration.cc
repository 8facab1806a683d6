#include "common/data/calibration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "common/data/sim_llm/random.h"
#include "common/data/stats.h"
#include "common/data/twin.h"

namespace grace::data {
namespace {

double Dist2(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return s;
}

// Lloyd's k-means with k-means++ seeding; returns assignment and centroids.
struct Clustering {
  std::vector<int> assignment;
  std::vector<std::vector<double>> centroids;
  double inertia = std::numeric_limits<double>::infinity();
};

Clustering KMeansOnce(const std::vector<std::vector<double>>& x, int k, Rng& rng) {
  const size_t n = x.size();
  Clustering c;
  c.centroids.push_back(x[UniformBelow(rng, n)]);
  std::vector<double> d2(n);
  while (static_cast<int>(c.centroids.size()) < k) {
    double total = 0;
    for (size_t i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (const auto& m : c.centroids) best = std::min(best, Dist2(x[i], m));
      d2[i] = best;
      total += best;
    }
    double r = Uniform01(rng) * total;
    size_t pick = n - 1;
    for (size_t i = 0; i < n; ++i) {
      r -= d2[i];
      if (r < 0) {
        pick = i;
        break;
      }
    }
    c.centroids.push_back(x[pick]);
  }
  c.assignment.assign(n, 0);
  for (int iter = 0; iter < 300; ++iter) {
    bool changed = false;
    for (size_t i = 0; i < n; ++i) {
      int best = 0;
      double bd = std::numeric_limits<double>::infinity();
      for (int j = 0; j < k; ++j) {
        const double d = Dist2(x[i], c.centroids[j]);
        if (d < bd) {
          bd = d;
          best = j;
        }
      }
      if (best != c.assignment[i] || iter == 0) changed |= best != c.assignment[i];
      c.assignment[i] = best;
    }
    std::vector<std::vector<double>> sum(k, std::vector<double>(x[0].size(), 0.0));
    std::vector<int> count(k, 0);
    for (size_t i = 0; i < n; ++i) {
      ++count[c.assignment[i]];
      for (size_t d = 0; d < x[i].size(); ++d) sum[c.assignment[i]][d] += x[i][d];
    }
    for (int j = 0; j < k; ++j) {
      if (count[j] == 0) continue;
      for (auto& v : sum[j]) v /= count[j];
      c.centroids[j] = sum[j];
    }
    if (!changed && iter > 0) break;
  }
  c.inertia = 0;
  for (size_t i = 0; i < n; ++i) c.inertia += Dist2(x[i], c.centroids[c.assignment[i]]);
  return c;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

// Solves a x = b (a square, symmetric positive definite here) by Gaussian
// elimination with partial pivoting.
std::vector<double> Solve(std::vector<std::vector<double>> a, std::vector<double> b) {
  const size_t n = b.size();
  for (size_t col = 0; col < n; ++col) {
    size_t pivot = col;
    for (size_t r = col + 1; r < n; ++r) {
      if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
    }
    std::swap(a[col], a[pivot]);
    std::swap(b[col], b[pivot]);
    for (size_t r = col + 1; r < n; ++r) {
      const double f = a[r][col] / a[col][col];
      for (size_t c = col; c < n; ++c) a[r][c] -= f * a[col][c];
      b[r] -= f * b[col];
    }
  }
  std::vector<double> x(n);
  for (size_t i = n; i-- > 0;) {
    double s = b[i];
    for (size_t c = i + 1; c < n; ++c) s -= a[i][c] * x[c];
    x[i] = s / a[i][i];
  }
  return x;
}

double Pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const double mx = Mean(x), my = Mean(y);
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0;
}

}  // namespace

DisagreementFit FitDisagreementModel(const Dataset& real, double ridge_alpha, double log_offset) {
  DisagreementFit fit;
  const auto v = PerSceneActionVariance(real);
  const size_t n = real.scenes.size();
  const int p = kDisagreementFeatureCount;
  std::vector<DisagreementFeatureVector> f(n);
  for (size_t i = 0; i < n; ++i) f[i] = DisagreementFeatures(real.scenes[i]);
  fit.feature_mean.assign(p, 0.0);
  for (const auto& row : f) {
    for (int j = 0; j < p; ++j) fit.feature_mean[j] += row[j] / static_cast<double>(n);
  }
  // Centred normal equations: (Xc'Xc + alpha I) beta = Xc'(y - mean y).
  std::vector<std::vector<double>> xtx(p, std::vector<double>(p, 0.0));
  for (const auto& row : f) {
    for (int j = 0; j < p; ++j) {
      for (int k = 0; k < p; ++k) xtx[j][k] += (row[j] - fit.feature_mean[j]) * (row[k] - fit.feature_mean[k]);
    }
  }
  for (int j = 0; j < p; ++j) xtx[j][j] += ridge_alpha;
  for (int slot = 0; slot < real.slot_count(); ++slot) {
    std::vector<double> y(n);
    for (size_t i = 0; i < n; ++i) y[i] = std::log(v[i][slot] + log_offset);
    const double my = Mean(y);
    std::vector<double> xty(p, 0.0);
    for (size_t i = 0; i < n; ++i) {
      for (int j = 0; j < p; ++j) xty[j] += (f[i][j] - fit.feature_mean[j]) * (y[i] - my);
    }
    std::vector<double> beta = Solve(xtx, xty);
    double intercept = my;
    for (int j = 0; j < p; ++j) intercept -= beta[j] * fit.feature_mean[j];
    fit.intercept.push_back(intercept);
    fit.coefficients.push_back(std::move(beta));
  }
  return fit;
}

double WeakLabelDisagreementCorrelation(const Dataset& dataset, uint64_t seed) {
  const auto labels = UncertainClusterLabels(dataset, seed);
  std::vector<double> x, y;
  for (size_t i = 0; i < labels.size(); ++i) {
    x.push_back(labels[i]);
    y.push_back(SceneDisagreement(dataset.scenes[i]));
  }
  return Pearson(x, y);
}

std::vector<int> UncertainClusterLabels(const Dataset& dataset, uint64_t seed, int restarts) {
  const auto v = PerSceneActionVariance(dataset);
  if (v.size() < 2) return std::vector<int>(v.size(), 0);
  Rng rng(seed);
  Clustering best;
  for (int r = 0; r < restarts; ++r) {
    Clustering c = KMeansOnce(v, 2, rng);
    if (c.inertia < best.inertia) best = std::move(c);
  }
  const int uncertain = Mean(best.centroids[1]) > Mean(best.centroids[0]) ? 1 : 0;
  std::vector<int> labels(v.size());
  for (size_t i = 0; i < v.size(); ++i) labels[i] = best.assignment[i] == uncertain ? 1 : 0;
  return labels;
}

double UncertainClusterShare(const Dataset& dataset, uint64_t seed, int restarts) {
  const auto labels = UncertainClusterLabels(dataset, seed, restarts);
  double s = 0;
  for (int l : labels) s += l;
  return labels.empty() ? 0 : s / labels.size();
}

LogVarianceStats ClusterLogVariance(const Dataset& dataset, const std::vector<int>& labels, double epsilon) {
  const auto v = PerSceneActionVariance(dataset);
  std::vector<double> values[3];
  for (size_t i = 0; i < v.size(); ++i) {
    double s = 0;
    for (double x : v[i]) s += std::log(x + epsilon);
    const double value = v[i].empty() ? 0 : s / v[i].size();
    values[2].push_back(value);
    if (i < labels.size()) values[labels[i] == 1 ? 1 : 0].push_back(value);
  }
  LogVarianceStats out;
  for (int c = 0; c < 3; ++c) {
    out.mean[c] = Mean(values[c]);
    double q = 0;
    for (double x : values[c]) q += (x - out.mean[c]) * (x - out.mean[c]);
    out.std[c] = values[c].empty() ? 0 : std::sqrt(q / values[c].size());
  }
  return out;
}

void AddCheck(TwinCalibration& c, std::string name, double twin, double target, double bound, std::string kind,
              std::string source) {
  CalibrationCheck k;
  k.name = std::move(name);
  k.twin = twin;
  k.target = target;
  k.bound = bound;
  k.passed = std::isfinite(twin) && std::abs(twin - target) <= bound + 1e-12;
  k.kind = std::move(kind);
  k.source = std::move(source);
  c.checks.push_back(std::move(k));
}

TwinCalibration CalibrateTwin(const Dataset& twin, const Dataset& real) {
  TwinCalibration c;
  const DatasetSummary t = Summarize(MannersDbView(twin));
  const DatasetSummary r = Summarize(real);
  c.slot_names = r.slot_names;
  c.twin_mean = t.action_mean;
  c.twin_std = t.action_std;
  c.real_mean = r.action_mean;
  c.real_std = r.action_std;
  c.twin_mean_variance = t.mean_action_variance;
  c.real_mean_variance = r.mean_action_variance;
  const std::vector<int> labels = UncertainClusterLabels(twin);
  double share = 0;
  for (int l : labels) share += l;
  c.twin_uncertain_share = labels.empty() ? 0 : share / labels.size();
  c.real_uncertain_share = UncertainClusterShare(real);
  c.twin_label_disagreement_correlation = WeakLabelDisagreementCorrelation(twin);
  c.real_label_disagreement_correlation = WeakLabelDisagreementCorrelation(real);
  c.twin_log_variance = ClusterLogVariance(twin, labels, kPaperLogVarianceEpsilon);
  for (const auto& p : SimLlmPresets()) c.llm.push_back(FitSimLlm(twin, p, labels));

  const std::string real_db = "real MANNERS-DB";
  for (size_t s = 0; s < c.twin_mean.size() && s < c.real_mean.size(); ++s) {
    AddCheck(c, c.slot_names[s] + " mean", c.twin_mean[s], c.real_mean[s], 0.15, "fitted", real_db);
    AddCheck(c, c.slot_names[s] + " std", c.twin_std[s], c.real_std[s], 0.15, "fitted", real_db);
  }
  AddCheck(c, "mean per-action variance", c.twin_mean_variance, c.real_mean_variance, 0.15 * c.real_mean_variance,
           "fitted", real_db);
  AddCheck(c, "uncertain-cluster share", c.twin_uncertain_share, 0.375, 0.075, "prediction",
           "docs/METHOD.md section 2 (0.30-0.45)");
  const char* clusters[3] = {"certain", "uncertain", "whole"};
  // The paper's cluster statistics (docs/METHOD.md 1.1).
  const double lv_mean[3] = {-0.59, 0.25, -0.31}, lv_std[3] = {0.41, 0.36, 0.56};
  for (int k = 0; k < 3; ++k) {
    // Fitted since generator version 4 (kContestedShare in twin_constants.h).
    AddCheck(c, fmt::format("mean log-variance, {}", clusters[k]), c.twin_log_variance.mean[k], lv_mean[k], 0.15,
             "fitted", "paper section V-B");
    AddCheck(c, fmt::format("std of log-variance, {}", clusters[k]), c.twin_log_variance.std[k], lv_std[k], 0.15,
             "fitted", "paper section V-B");
  }
  const auto presets = SimLlmPresets();
  for (size_t i = 0; i < presets.size() && i < c.llm.size(); ++i) {
    const auto& p = presets[i];
    const auto& l = c.llm[i];
    struct Row {
      const char* name;
      const LlmRowFit& fit;
      const PublishedLlmRow& paper;
      const char* kind;
      double bound;
    };
    for (const Row& row : {Row{"whole", l.whole, p.whole, "fitted", 0.03},
                           Row{"uncertain", l.uncertain, p.uncertain, "prediction", 0.1},
                           Row{"certain", l.certain, p.certain, "prediction", 0.1}}) {
      const std::string base = fmt::format("sim {} {}", p.name, row.name);
      AddCheck(c, base + " RMSE", row.fit.rmse, row.paper.rmse, row.bound, row.kind, "paper Table II");
      AddCheck(c, base + " PCC", row.fit.pcc, row.paper.pcc, row.bound, row.kind, "paper Table II");
      AddCheck(c, base + " CCC", row.fit.ccc, row.paper.ccc, row.bound, row.kind, "paper Table II");
    }
  }
  return c;
}

std::vector<std::string> CalibrationViolations(const TwinCalibration& c) {
  std::vector<std::string> out;
  for (const auto& k : c.checks) {
    if (!k.passed) {
      out.push_back(fmt::format("{}: twin {:.3f} vs {} {:.3f} (bound {:.3f}, {})", k.name, k.twin, k.source, k.target,
                                k.bound, k.kind));
    }
  }
  return out;
}

std::string FormatCalibration(const TwinCalibration& c) {
  std::string out = "SYNTHETIC twin vs real MANNERS-DB and the GRACE paper (slot 8 = cleaning in circle scenes, "
                    "starting_conversation in arrow scenes)\n";
  out += fmt::format("{:<46} {:>8} {:>8} {:>7} {:>6} {:<10} {}\n", "check", "twin", "target", "bound", "ok", "kind",
                     "target from");
  for (const auto& k : c.checks) {
    out += fmt::format("{:<46} {:>8.3f} {:>8.3f} {:>7.3f} {:>6} {:<10} {}\n", k.name, k.twin, k.target, k.bound,
                       k.passed ? "yes" : "NO", k.kind, k.source);
  }
  out += fmt::format("weak label vs feature-derived disagreement (Pearson, no bound): twin {:.3f}, real {:.3f}\n",
                     c.twin_label_disagreement_correlation, c.real_label_disagreement_correlation);
  out += fmt::format("uncertain-cluster share of real MANNERS-DB: {:.3f}\n", c.real_uncertain_share);
  out += "simulated LLM RMSE std over annotations (paper's \"RMSE (std)\"; compared, not bounded):\n";
  const auto presets = SimLlmPresets();
  for (size_t i = 0; i < c.llm.size() && i < presets.size(); ++i) {
    out += fmt::format("  {:<14} whole {:.2f} (paper {:.2f}), uncertain {:.2f} ({:.2f}), certain {:.2f} ({:.2f})\n",
                       c.llm[i].preset, c.llm[i].whole.rmse_std, presets[i].whole.rmse_std, c.llm[i].uncertain.rmse_std,
                       presets[i].uncertain.rmse_std, c.llm[i].certain.rmse_std, presets[i].certain.rmse_std);
  }
  return out;
}

}  // namespace grace::data
