#include "common/eval/score_training.h"

#include <algorithm>
#include <limits>

#include "common/ml/nn/losses.h"

namespace grace::eval {

namespace nn = ml::nn;
using nn::Matrix;

namespace {

std::vector<float> ScaledScores(const std::vector<double>& scores) {
  std::vector<float> v(scores.size());
  for (size_t i = 0; i < scores.size(); ++i) v[i] = static_cast<float>((scores[i] - 1.0) / 4.0);
  return v;
}

// Pairs for the autoencoders: GRACE gets both conditions per annotation,
// the no-explanation correctors one (S_LLM -> S_human).
nn::AeSamples BuildAeSamples(const data::Dataset& ds, const LlmScores& llm, const std::vector<int>& annotations,
                             bool explanations, bool both_conditions) {
  const int slots = ds.slot_count();
  const int per = explanations && both_conditions ? 2 : 1;
  const Eigen::Index n = static_cast<Eigen::Index>(annotations.size()) * per;
  nn::AeSamples s;
  s.cond = Matrix::Zero(1, n);
  s.s_in.resize(slots, n);
  s.s_target.resize(slots, n);
  s.e_in = Matrix::Constant(core::kCategoryCount, n, 0.5f);
  s.e_target = Matrix::Constant(core::kCategoryCount, n, 0.5f);
  Eigen::Index col = 0;
  for (int ai : annotations) {
    const auto& a = ds.annotations[ai];
    const auto human = ScaledScores(a.scores);
    const auto llm_scaled = ScaledScores(llm.per_scene[a.scene_index]);
    Eigen::VectorXf labels = Eigen::VectorXf::Constant(core::kCategoryCount, 0.5f);
    if (a.explanation)
      for (int k = 0; k < core::kCategoryCount; ++k) labels(k) = static_cast<float>((*a.explanation)[k]);
    for (int c = 0; c < per; ++c, ++col) {
      s.cond(0, col) = static_cast<float>(c);
      for (int k = 0; k < slots; ++k) {
        s.s_in(k, col) = c == 0 ? llm_scaled[k] : human[k];
        s.s_target(k, col) = human[k];
      }
      if (explanations) {
        if (c == 0) s.e_in.col(col) = labels;  // c1 keeps E_noise = 0.5
        s.e_target.col(col) = labels;
      }
    }
  }
  return s;
}

FeatureScaler FitScaler(const data::Dataset& ds, const std::vector<int>& annotations) {
  const int nf = core::ModelFeatureCount(ds.kind);
  FeatureScaler sc;
  sc.min = Eigen::VectorXf::Constant(nf, std::numeric_limits<float>::infinity());
  Eigen::VectorXf max = Eigen::VectorXf::Constant(nf, -std::numeric_limits<float>::infinity());
  for (int ai : annotations) {
    const auto f = core::ModelFeatures(ds.scenes[ds.annotations[ai].scene_index], ds.kind);
    for (int k = 0; k < nf; ++k) {
      sc.min(k) = std::min(sc.min(k), static_cast<float>(f[k]));
      max(k) = std::max(max(k), static_cast<float>(f[k]));
    }
  }
  sc.range = (max - sc.min).cwiseMax(1e-12f);
  return sc;
}

nn::MlpSamples BuildMlpSamples(const data::Dataset& ds, const std::vector<int>& annotations, const FeatureScaler& sc) {
  const int nf = core::ModelFeatureCount(ds.kind);
  nn::MlpSamples s;
  s.x.resize(nf, static_cast<Eigen::Index>(annotations.size()));
  s.y.resize(ds.slot_count(), static_cast<Eigen::Index>(annotations.size()));
  for (size_t i = 0; i < annotations.size(); ++i) {
    const auto& a = ds.annotations[annotations[i]];
    const auto f = core::ModelFeatures(ds.scenes[a.scene_index], ds.kind);
    for (int k = 0; k < nf; ++k) s.x(k, i) = (static_cast<float>(f[k]) - sc.min(k)) / sc.range(k);
    const auto y = ScaledScores(a.scores);
    for (int k = 0; k < ds.slot_count(); ++k) s.y(k, i) = y[k];
  }
  return s;
}

}  // namespace

std::vector<int> Pick(const std::vector<int>& from, const std::vector<int>& positions) {
  std::vector<int> out;
  out.reserve(positions.size());
  for (int p : positions) out.push_back(from[p]);
  return out;
}

Trained TrainOne(const data::Dataset& ds, const LlmScores* llm, Approach approach, const GridPoint& point,
                 const std::vector<int>& train, const std::vector<int>& val, const EvalOptions& o, uint64_t seed) {
  Trained t;
  nn::TrainOptions to = o.train;
  to.adam.lr = point.lr;
  to.seed = seed;
  if (o.on_epoch) to.on_epoch = o.on_epoch;
  nn::Rng init(seed ^ 0x9E3779B97F4A7C15ull);
  if (approach == Approach::kMlp) {
    t.scaler = FitScaler(ds, train);
    const auto tr = BuildMlpSamples(ds, train, t.scaler), va = BuildMlpSamples(ds, val, t.scaler);
    t.mlp = std::make_unique<nn::MlpRegressor>(static_cast<int>(tr.x.rows()), ds.slot_count());
    t.mlp->InitTorchDefault(init);
    t.report = nn::Train(*t.mlp, tr, va, to);
  } else {
    const bool expl = NeedsExplanations(approach);
    const auto tr = BuildAeSamples(ds, *llm, train, expl, true), va = BuildAeSamples(ds, *llm, val, expl, true);
    t.ae = std::make_unique<nn::Autoencoder>(ConfigFor(approach, ds.slot_count(), point));
    t.ae->InitTorchDefault(init);
    t.report = nn::Train(*t.ae, tr, va, to);
  }
  t.val_loss = t.report.best_val;
  return t;
}

std::vector<std::vector<double>> Predict(const data::Dataset& ds, const LlmScores* llm, Approach approach,
                                         const Trained* model, const std::vector<int>& train,
                                         const std::vector<int>& test) {
  const int slots = ds.slot_count();
  std::vector<std::vector<double>> out(test.size(), std::vector<double>(slots, 0.0));
  if (approach == Approach::kTrainMean) {
    std::vector<double> mean(slots, 0.0);
    for (int ai : train)
      for (int s = 0; s < slots; ++s) mean[s] += ds.annotations[ai].scores[s];
    for (double& m : mean) m /= std::max<size_t>(1, train.size());
    for (auto& row : out) row = mean;
    return out;
  }
  if (approach == Approach::kRawLlm) {
    for (size_t i = 0; i < test.size(); ++i) out[i] = llm->per_scene[ds.annotations[test[i]].scene_index];
    return out;
  }
  Matrix pred;
  if (approach == Approach::kMlp) {
    const auto s = BuildMlpSamples(ds, test, model->scaler);
    model->mlp->Predict(s.x, pred);
  } else {
    // Correction condition only: (c0, S_LLM, E_human).
    const auto s = BuildAeSamples(ds, *llm, test, NeedsExplanations(approach), false);
    model->ae->Infer(s.cond, s.s_in, s.e_in, &pred, nullptr);
  }
  for (size_t i = 0; i < test.size(); ++i)
    for (int s = 0; s < slots; ++s) out[i][s] = std::clamp(pred(s, i) * 4.0 + 1.0, 1.0, 5.0);
  return out;
}

std::vector<int> Participating(const data::Dataset& ds, const LlmScores* llm, Approach approach) {
  std::vector<int> out;
  for (size_t a = 0; a < ds.annotations.size(); ++a) {
    const auto& ann = ds.annotations[a];
    if (UsesLlm(approach) && (llm == nullptr || llm->per_scene[ann.scene_index].empty())) continue;
    if (NeedsExplanations(approach) && !ann.explanation) continue;
    out.push_back(static_cast<int>(a));
  }
  return out;
}

}  // namespace grace::eval
