#include "common/data/calibration.h"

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

LlmFit FitSimLlm(const Dataset& dataset, const SimLlmPreset& preset) {
  LlmFit fit;
  fit.preset = std::string(preset.name);
  fit.target_rmse = preset.target_rmse;
  fit.target_pcc = preset.target_pcc;
  // Expected score per scene x slot, then paired with every annotation.
  std::vector<std::vector<double>> llm(dataset.scenes.size());
  for (size_t s = 0; s < dataset.scenes.size(); ++s) {
    const auto& scene = dataset.scenes[s];
    for (int slot = 0; slot < dataset.slot_count(); ++slot) {
      const auto p = SimulatedAnswerProbabilities(preset, scene, core::SlotAction(dataset.kind, slot, scene.using_circle()));
      double e = 0;
      for (int j = 0; j < 5; ++j) e += (j + 1) * p[j];
      llm[s].push_back(e);
    }
  }
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, se = 0;
  for (const auto& a : dataset.annotations) {
    for (int slot = 0; slot < dataset.slot_count(); ++slot) {
      const double x = llm[a.scene_index][slot], y = a.scores[slot];
      n += 1;
      sx += x;
      sy += y;
      sxx += x * x;
      syy += y * y;
      sxy += x * y;
      se += (x - y) * (x - y);
    }
  }
  if (n < 2) return fit;
  fit.rmse = std::sqrt(se / n);
  const double cov = sxy / n - (sx / n) * (sy / n);
  const double vx = sxx / n - (sx / n) * (sx / n), vy = syy / n - (sy / n) * (sy / n);
  fit.pcc = vx > 0 && vy > 0 ? cov / std::sqrt(vx * vy) : 0;
  return fit;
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
  c.twin_uncertain_share = UncertainClusterShare(twin);
  c.real_uncertain_share = UncertainClusterShare(real);
  c.twin_label_disagreement_correlation = WeakLabelDisagreementCorrelation(twin);
  c.real_label_disagreement_correlation = WeakLabelDisagreementCorrelation(real);
  for (const auto& p : SimLlmPresets()) c.llm.push_back(FitSimLlm(twin, p));
  return c;
}

std::vector<std::string> CalibrationViolations(const TwinCalibration& c) {
  std::vector<std::string> out;
  for (size_t s = 0; s < c.twin_mean.size() && s < c.real_mean.size(); ++s) {
    if (std::abs(c.twin_mean[s] - c.real_mean[s]) > 0.15) {
      out.push_back(fmt::format("{} mean {:.3f} vs real {:.3f} (bound 0.15)", c.slot_names[s], c.twin_mean[s], c.real_mean[s]));
    }
    if (std::abs(c.twin_std[s] - c.real_std[s]) > 0.15) {
      out.push_back(fmt::format("{} std {:.3f} vs real {:.3f} (bound 0.15)", c.slot_names[s], c.twin_std[s], c.real_std[s]));
    }
  }
  if (std::abs(c.twin_mean_variance - c.real_mean_variance) > 0.15 * c.real_mean_variance) {
    out.push_back(fmt::format("mean per-action variance {:.3f} vs real {:.3f} (bound 15%)", c.twin_mean_variance,
                              c.real_mean_variance));
  }
  if (c.twin_uncertain_share < 0.3 || c.twin_uncertain_share > 0.45) {
    out.push_back(fmt::format("uncertain-cluster share {:.3f} outside [0.30, 0.45]", c.twin_uncertain_share));
  }
  for (const auto& l : c.llm) {
    if (std::abs(l.rmse - l.target_rmse) > 0.1) {
      out.push_back(fmt::format("{} RMSE {:.3f} vs target {:.3f} (bound 0.1)", l.preset, l.rmse, l.target_rmse));
    }
    if (std::abs(l.pcc - l.target_pcc) > 0.1) {
      out.push_back(fmt::format("{} PCC {:.3f} vs target {:.3f} (bound 0.1)", l.preset, l.pcc, l.target_pcc));
    }
  }
  return out;
}

std::string FormatCalibration(const TwinCalibration& c) {
  std::string out = "SYNTHETIC twin vs real MANNERS-DB (slot 8 = cleaning in circle scenes, starting_conversation in arrow scenes)\n";
  out += fmt::format("{:<36} {:>9} {:>9} {:>9} {:>9}\n", "action", "twin mean", "real mean", "twin std", "real std");
  for (size_t s = 0; s < c.twin_mean.size(); ++s) {
    out += fmt::format("{:<36} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.3f}\n", c.slot_names[s], c.twin_mean[s], c.real_mean[s],
                       c.twin_std[s], c.real_std[s]);
  }
  out += fmt::format("mean per-action variance: twin {:.3f}, real {:.3f} ({:+.1f}%)\n", c.twin_mean_variance,
                     c.real_mean_variance, 100 * (c.twin_mean_variance / c.real_mean_variance - 1));
  out += fmt::format("uncertain-cluster share: twin {:.3f}, real {:.3f}\n", c.twin_uncertain_share, c.real_uncertain_share);
  out += fmt::format("weak label vs feature-derived disagreement (Pearson, no bound): twin {:.3f}, real {:.3f}\n",
                     c.twin_label_disagreement_correlation, c.real_label_disagreement_correlation);
  out += fmt::format("simulated LLM vs human scores{}:\n", SimLlmTargetsAreAssumed() ? " (targets ASSUMED, see sim_llm.cc)" : "");
  for (const auto& l : c.llm) {
    out += fmt::format("  {:<14} RMSE {:.3f} (target {:.2f})  PCC {:.3f} (target {:.2f})\n", l.preset, l.rmse,
                       l.target_rmse, l.pcc, l.target_pcc);
  }
  return out;
}

}  // namespace grace::data
