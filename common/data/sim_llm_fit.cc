// Fits the simulated LLM presets to Table II (docs/METHOD.md section 2): the
// row statistics a preset gives on a dataset, and the Nelder-Mead fit of a
// preset's belief parameters. Apart from calibration.cc, which checks the
// whole twin, because this half is only the LLM's side of it.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "common/data/calibration.h"
#include "common/data/sim_llm/random.h"
#include "common/data/stats.h"
#include "common/data/twin.h"

namespace grace::data {
namespace {

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

}  // namespace

namespace {

// Pooled moments of (llm, human) pairs.
struct PairMoments {
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, se = 0;
  void Add(double x, double y) {
    n += 1;
    sx += x;
    sy += y;
    sxx += x * x;
    syy += y * y;
    sxy += x * y;
    se += (x - y) * (x - y);
  }
  LlmRowFit Row(const std::vector<double>& annotation_rmse) const {
    LlmRowFit r;
    r.pairs = static_cast<long>(n);
    if (n < 2) return r;
    r.rmse = std::sqrt(se / n);
    const double mx = sx / n, my = sy / n;
    const double cov = sxy / n - mx * my;
    const double vx = sxx / n - mx * mx, vy = syy / n - my * my;
    r.pcc = vx > 0 && vy > 0 ? cov / std::sqrt(vx * vy) : 0;
    r.ccc = 2 * cov / (vx + vy + (mx - my) * (mx - my));
    const double m = Mean(annotation_rmse);
    double v = 0;
    for (double e : annotation_rmse) v += (e - m) * (e - m);
    r.rmse_std = annotation_rmse.empty() ? 0 : std::sqrt(v / annotation_rmse.size());
    return r;
  }
};

}  // namespace

LlmFit FitSimLlm(const Dataset& dataset, const SimLlmPreset& preset, const std::vector<int>& labels) {
  LlmFit fit;
  fit.preset = std::string(preset.name);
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
  PairMoments m[3];  // whole, uncertain, certain
  std::vector<double> per_annotation[3];
  for (const auto& a : dataset.annotations) {
    const bool have_label = a.scene_index < static_cast<int>(labels.size());
    const int cluster = have_label ? (labels[a.scene_index] == 1 ? 1 : 2) : -1;
    double se = 0;
    for (int slot = 0; slot < dataset.slot_count(); ++slot) {
      const double x = llm[a.scene_index][slot], y = a.scores[slot];
      m[0].Add(x, y);
      if (cluster > 0) m[cluster].Add(x, y);
      se += (x - y) * (x - y);
    }
    const double rmse = std::sqrt(se / dataset.slot_count());
    per_annotation[0].push_back(rmse);
    if (cluster > 0) per_annotation[cluster].push_back(rmse);
  }
  fit.whole = m[0].Row(per_annotation[0]);
  fit.uncertain = m[1].Row(per_annotation[1]);
  fit.certain = m[2].Row(per_annotation[2]);
  return fit;
}

SimLlmPreset FitSimLlmPreset(const Dataset& dataset, const SimLlmPreset& start, int iterations) {
  // x = (shrink, bias, log noise, log temperature). Loss: squared distance
  // of whole-data RMSE, PCC and CCC to Table II's whole row (equal weights:
  // all three are published to two decimals).
  auto preset_at = [&](const std::array<double, 4>& x) {
    SimLlmPreset p = start;
    p.shrink = x[0];
    p.bias = x[1];
    p.noise = std::exp(x[2]);
    p.temperature = std::exp(x[3]);
    return p;
  };
  auto loss = [&](const std::array<double, 4>& x) {
    if (x[0] < 0 || x[0] > 1.5 || x[3] < std::log(0.2) || x[3] > std::log(3.0) || x[2] > std::log(3.0)) return 1e9;
    const LlmRowFit r = FitSimLlm(dataset, preset_at(x)).whole;
    const auto& t = start.whole;
    return (r.rmse - t.rmse) * (r.rmse - t.rmse) + (r.pcc - t.pcc) * (r.pcc - t.pcc) + (r.ccc - t.ccc) * (r.ccc - t.ccc);
  };
  using Point = std::array<double, 4>;
  std::vector<Point> simplex(5);
  simplex[0] = {start.shrink, start.bias, std::log(std::max(start.noise, 1e-3)), std::log(start.temperature)};
  const double step[4] = {0.15, 0.15, 0.3, 0.2};
  for (int i = 0; i < 4; ++i) {
    simplex[i + 1] = simplex[0];
    simplex[i + 1][i] += step[i];
  }
  std::vector<double> f(5);
  for (int i = 0; i < 5; ++i) f[i] = loss(simplex[i]);
  for (int it = 0; it < iterations; ++it) {
    std::vector<int> order = {0, 1, 2, 3, 4};
    std::sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
    std::vector<Point> s2;
    std::vector<double> f2;
    for (int i : order) {
      s2.push_back(simplex[i]);
      f2.push_back(f[i]);
    }
    simplex = s2;
    f = f2;
    Point centroid{};
    for (int i = 0; i < 4; ++i) {
      for (int d = 0; d < 4; ++d) centroid[d] += simplex[i][d] / 4;
    }
    auto along = [&](double t) {
      Point p;
      for (int d = 0; d < 4; ++d) p[d] = centroid[d] + t * (simplex[4][d] - centroid[d]);
      return p;
    };
    const Point reflected = along(-1);
    const double fr = loss(reflected);
    if (fr < f[0]) {
      const Point expanded = along(-2);
      const double fe = loss(expanded);
      if (fe < fr) {
        simplex[4] = expanded;
        f[4] = fe;
      } else {
        simplex[4] = reflected;
        f[4] = fr;
      }
    } else if (fr < f[3]) {
      simplex[4] = reflected;
      f[4] = fr;
    } else {
      const Point contracted = along(0.5);
      const double fc = loss(contracted);
      if (fc < f[4]) {
        simplex[4] = contracted;
        f[4] = fc;
      } else {
        for (int i = 1; i < 5; ++i) {
          for (int d = 0; d < 4; ++d) simplex[i][d] = simplex[0][d] + 0.5 * (simplex[i][d] - simplex[0][d]);
          f[i] = loss(simplex[i]);
        }
      }
    }
  }
  int best = 0;
  for (int i = 1; i < 5; ++i) {
    if (f[i] < f[best]) best = i;
  }
  return preset_at(simplex[best]);
}

}  // namespace grace::data
