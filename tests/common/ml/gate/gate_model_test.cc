#include "common/ml/gate/gate_model.h"

#include <random>

#include <gtest/gtest.h>

#include "common/eval/classification_metrics.h"

namespace grace::ml {
namespace {

using eval::BalancedAccuracy;
using eval::Confusion;

// Two Gaussian blobs, 120 certain and 60 uncertain, far apart in 6 features
// with different scales (so the standardiser matters).
void ToyData(uint64_t seed, Eigen::MatrixXd* x, std::vector<int>* y, int n0 = 120, int n1 = 60) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const int d = 6;
  x->resize(n0 + n1, d);
  y->clear();
  for (int i = 0; i < n0 + n1; ++i) {
    const int label = i < n0 ? 0 : 1;
    for (int j = 0; j < d; ++j) (*x)(i, j) = (noise(rng) + (label ? 3.0 : -1.0)) * (j + 1) * 10.0 + 50.0 * j;
    y->push_back(label);
  }
}

HyperParams ToyParams(GateFamily f) {
  switch (f) {
    case GateFamily::kLr: return {{"C", 1.0}};
    case GateFamily::kSvm: return {{"C", 1.0}, {"gamma", 0.1}};
    case GateFamily::kSvmBagging: return {{"C", 1.0}, {"gamma", 0.1}, {"n_estimators", 5}};
    case GateFamily::kRf: return {{"n_estimators", 30}, {"max_depth", 4}};
    case GateFamily::kGb: return {{"n_estimators", 30}, {"max_depth", 2}};
    case GateFamily::kKnn: return {{"n_neighbors", 5}};
    case GateFamily::kMlp: return {{"hidden_layer_sizes", {16}}, {"max_iter", 100}};
  }
  return {};
}

class FamilyTest : public ::testing::TestWithParam<GateFamily> {};

TEST_P(FamilyTest, SeparatesToyDataAndRoundTripsExactly) {
  Eigen::MatrixXd x, xt;
  std::vector<int> y, yt;
  ToyData(1, &x, &y);
  ToyData(2, &xt, &yt);
  const GateSpec spec{GetParam(), false};
  FitOptions fit;
  fit.seed = 3;
  fit.balanced_class_weights = true;
  fit.probability = true;
  StatusOr<GateModel> model = GateModel::Fit(spec, ToyParams(spec.family), x, y, fit);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const std::vector<int> labels = model->PredictLabel(xt);
  EXPECT_GE(BalancedAccuracy(Confusion(yt, labels)), 0.95) << spec.name();
  const std::vector<double> p = model->PredictProbability(xt);
  ASSERT_EQ(p.size(), yt.size());
  // Probabilities order the classes and agree with the threshold.
  int agree = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_GE(p[i], 0.0);
    EXPECT_LE(p[i], 1.0);
    agree += (p[i] >= model->threshold()) == (labels[i] == 1);
  }
  EXPECT_GE(agree, static_cast<int>(0.95 * p.size())) << spec.name();

  // Save -> text -> load gives bit-identical outputs.
  const std::string text = model->ToJson().dump();
  StatusOr<GateModel> loaded = GateModel::FromJson(nlohmann::json::parse(text), 6);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->PredictProbability(xt), p) << spec.name();
  EXPECT_EQ(loaded->PredictLabel(xt), labels) << spec.name();
  EXPECT_EQ(loaded->threshold(), model->threshold());

  // A payload for the wrong feature count is refused.
  EXPECT_FALSE(GateModel::FromJson(nlohmann::json::parse(text), 5).ok()) << spec.name();
}

TEST_P(FamilyTest, SameSeedSameModel) {
  Eigen::MatrixXd x;
  std::vector<int> y;
  ToyData(4, &x, &y);
  const GateSpec spec{GetParam(), true};
  FitOptions fit;
  fit.seed = 11;
  StatusOr<GateModel> a = GateModel::Fit(spec, ToyParams(spec.family), x, y, fit);
  StatusOr<GateModel> b = GateModel::Fit(spec, ToyParams(spec.family), x, y, fit);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->PredictProbability(x), b->PredictProbability(x));
}

INSTANTIATE_TEST_SUITE_P(AllFamilies, FamilyTest, ::testing::ValuesIn(AllGateFamilies().begin(), AllGateFamilies().end()),
                         [](const auto& info) { return std::string(GateFamilyName(info.param)); });

TEST(GateModelTest, ScalerIsFittedOnTrainingRowsOnly) {
  Eigen::MatrixXd x;
  std::vector<int> y;
  ToyData(5, &x, &y);
  StatusOr<GateModel> m = GateModel::Fit({GateFamily::kLr, false}, {{"C", 1.0}}, x, y, {});
  ASSERT_TRUE(m.ok());
  const Eigen::RowVectorXd mean = x.colwise().mean();
  EXPECT_TRUE(m->scaler().mean.isApprox(mean, 1e-12));
  const Eigen::RowVectorXd sd = ((x.rowwise() - mean).array().square().colwise().mean()).sqrt();
  EXPECT_TRUE(m->scaler().scale.isApprox(sd, 1e-12));
}

TEST(GateModelTest, ConstantFeatureGetsUnitScale) {
  Eigen::MatrixXd x(4, 2);
  x << 1, 7, 2, 7, 3, 7, 4, 7;
  const Standardizer s = Standardizer::Fit(x);
  EXPECT_EQ(s.scale[1], 1.0);
  EXPECT_TRUE(s.Apply(x).col(1).isZero());
}

TEST(GateModelTest, OversamplingBalancesClasses) {
  const std::vector<int> y = {0, 0, 0, 0, 0, 0, 0, 1, 1, 0};
  const std::vector<int> idx = OversampleIndices(y, 1);
  int count[2] = {0, 0};
  for (int i : idx) ++count[y[i]];
  EXPECT_EQ(count[0], 8);
  EXPECT_EQ(count[1], 8);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(idx[i], i);  // originals kept, in order
}

TEST(GateModelTest, BadHyperParametersAreNamed) {
  StatusOr<std::unique_ptr<Classifier>> c = MakeClassifier(GateFamily::kSvm, {{"C", -1.0}});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("'C'"), std::string::npos) << c.status().message();
  c = MakeClassifier(GateFamily::kKnn, {{"neighbours", 3}});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("neighbours"), std::string::npos);
  c = MakeClassifier(GateFamily::kKnn, {{"weights", "cosine"}});
  EXPECT_FALSE(c.ok());
}

TEST(GateModelTest, RefusesOneClassOrMismatchedData) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(10, 3);
  std::vector<int> y(10, 0);
  EXPECT_EQ(GateModel::Fit({GateFamily::kLr, false}, {}, x, y, {}).status().code(), StatusCode::kInvalidArgument);
  y.resize(9);
  EXPECT_EQ(GateModel::Fit({GateFamily::kLr, false}, {}, x, y, {}).status().code(), StatusCode::kInvalidArgument);
}

TEST(GateModelTest, SpecNames) {
  std::vector<std::string> names;
  for (const GateSpec& s : TableOneSpecs()) names.push_back(s.name());
  EXPECT_EQ(names, (std::vector<std::string>{"lr", "rf", "svm", "svm_bagging", "gb", "gb_oversampled", "knn",
                                             "knn_oversampled", "mlp", "mlp_oversampled"}));
  StatusOr<GateSpec> s = ParseGateSpec("knn_oversampled");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->family, GateFamily::kKnn);
  EXPECT_TRUE(s->oversample);
  EXPECT_TRUE(ParseGateFamily("svm-bagging").ok());
  EXPECT_FALSE(ParseGateFamily("tree").ok());
}


// BaggingClassifier(SVC(probability=True)): labels are the argmax of the mean
// member probability, so they agree with P >= threshold (0.5) exactly.
TEST(GateModelTest, BaggedSvmProbabilityAggregationLabelsAreMeanProbabilityArgmax) {
  Eigen::MatrixXd x, xt;
  std::vector<int> y, yt;
  ToyData(6, &x, &y);
  ToyData(7, &xt, &yt);
  // Overlapping classes so that some rows are near the boundary.
  xt.col(0).array() *= 0.2;
  FitOptions fit;
  fit.seed = 5;
  fit.balanced_class_weights = true;
  const HyperParams params = {{"C", 1.0}, {"gamma", 0.1}, {"n_estimators", 5}, {"aggregation", "probability"}};
  StatusOr<GateModel> m = GateModel::Fit({GateFamily::kSvmBagging, false}, params, x, y, fit);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->threshold(), 0.5);
  const std::vector<double> p = m->PredictProbability(xt);
  const std::vector<int> labels = m->PredictLabel(xt);
  for (size_t i = 0; i < p.size(); ++i) EXPECT_EQ(labels[i], p[i] > 0.5 ? 1 : 0) << "row " << i << " p " << p[i];
  EXPECT_GE(BalancedAccuracy(Confusion(y, m->PredictLabel(x))), 0.95);
  // Round trip keeps the aggregation.
  StatusOr<GateModel> loaded = GateModel::FromJson(nlohmann::json::parse(m->ToJson().dump()), 6);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->PredictLabel(xt), labels);
  EXPECT_EQ(loaded->threshold(), 0.5);
}

// Vote (BaggingClassifier over SVC(probability=False), scikit-learn's
// default) is what a bagged SVM without an "aggregation" key does; unknown
// aggregations and an aggregation on the plain SVM are refused.
TEST(GateModelTest, BaggedSvmVoteIsTheDefaultAggregation) {
  Eigen::MatrixXd x;
  std::vector<int> y;
  ToyData(8, &x, &y);
  FitOptions fit;
  fit.seed = 2;
  fit.balanced_class_weights = true;
  const HyperParams vote = {{"C", 1.0}, {"gamma", 0.1}, {"n_estimators", 3}};
  HyperParams explicit_vote = vote;
  explicit_vote["aggregation"] = "vote";
  StatusOr<GateModel> a = GateModel::Fit({GateFamily::kSvmBagging, false}, vote, x, y, fit);
  StatusOr<GateModel> b = GateModel::Fit({GateFamily::kSvmBagging, false}, explicit_vote, x, y, fit);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->PredictLabel(x), b->PredictLabel(x));
  EXPECT_EQ(a->PredictProbability(x), b->PredictProbability(x));
  StatusOr<std::unique_ptr<Classifier>> bad =
      MakeClassifier(GateFamily::kSvmBagging, {{"aggregation", "mean"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("aggregation"), std::string::npos) << bad.status().message();
  // A plain SVM has no aggregation.
  EXPECT_FALSE(MakeClassifier(GateFamily::kSvm, {{"aggregation", "vote"}}).ok());
}

// scikit-learn's MLPClassifier stops when the training loss has not improved
// by tol for MORE than n_iter_no_change epochs: with tol = 1 no epoch after
// the first improves (the first epoch's loss is below 1 here and a log loss
// is >= 0, so no epoch beats it by tol = 1),
// so it trains 1 + (n_iter_no_change + 1) epochs.
TEST(GateModelTest, MlpStopsAfterMoreThanNIterNoChangeEpochs) {
  Eigen::MatrixXd x;
  std::vector<int> y;
  ToyData(9, &x, &y);
  FitOptions fit;
  fit.seed = 4;
  auto probabilities = [&](int max_iter) {
    const HyperParams p = {{"hidden_layer_sizes", {8}}, {"tol", 1.0}, {"n_iter_no_change", 3},
                           {"max_iter", max_iter}, {"learning_rate_init", 0.01}};
    StatusOr<GateModel> m = GateModel::Fit({GateFamily::kMlp, false}, p, x, y, fit);
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    return m.ok() ? m->PredictProbability(x) : std::vector<double>{};
  };
  const std::vector<double> stopped = probabilities(200);
  EXPECT_EQ(stopped, probabilities(5));   // 1 + (3 + 1) epochs
  EXPECT_NE(stopped, probabilities(4));   // not after 1 + 3
}

}  // namespace
}  // namespace grace::ml
