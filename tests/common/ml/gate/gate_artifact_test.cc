#include "common/ml/gate/gate_artifact.h"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "common/eval/gate_training.h"

namespace grace::ml {
namespace {

namespace fs = std::filesystem;
using eval::DatasetHash;
using eval::SceneFeatureMatrix;
using eval::TrainGateArtifact;
using eval::TrainGateOptions;

// 80 scenes: "crowded" scenes (many people) get disagreeing scores.
data::Dataset ToyDataset() {
  data::Dataset ds;
  ds.kind = core::DatasetKind::kMannersDb;
  ds.source = "toy";
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  for (int s = 0; s < 80; ++s) {
    core::Scene scene;
    scene.id = std::to_string(s);
    const bool crowded = s % 2 == 1;
    scene.features[core::kUsingCircleIndex] = 1;
    scene.features[2] = crowded ? 5 + (s % 3) : s % 2;
    for (int j = 3; j < core::kSceneFeatureCount; ++j) scene.features[j] = u(rng) * 10;
    ds.scenes.push_back(scene);
    for (int a = 0; a < 5; ++a) {
      data::Annotation ann;
      ann.scene_index = s;
      for (int k = 0; k < 8; ++k) ann.scores.push_back(crowded ? 1 + ((a + k) % 5) : 3 + (a == 0 && k == 0));
      ds.annotations.push_back(ann);
    }
  }
  return ds;
}

class ArtifactTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("grace_gate_artifact_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  static nlohmann::json Train(GateFamily family) {
    TrainGateOptions opt;
    opt.run_nested_cv = false;
    opt.cv.candidates = 4;
    opt.cv.inner_folds = 3;
    StatusOr<nlohmann::json> a = TrainGateArtifact(ToyDataset(), {family, false}, opt);
    EXPECT_TRUE(a.ok()) << a.status().ToString();
    return a.ok() ? *a : nlohmann::json();
  }
  void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

  fs::path dir_;
};

TEST_F(ArtifactTest, WriteLoadPredict) {
  const nlohmann::json artifact = Train(GateFamily::kSvm);
  ASSERT_FALSE(artifact.is_null());
  EXPECT_EQ(artifact["artifact_version"], kGateArtifactVersion);
  EXPECT_EQ(artifact["feature_schema"]["count"], 29);
  EXPECT_EQ(artifact["feature_schema"]["names"][0], "using_circle");
  EXPECT_EQ(artifact["dataset"]["hash"], DatasetHash(ToyDataset()));
  EXPECT_EQ(artifact["model_id"].get<std::string>().rfind("svm-", 0), 0u);
  ASSERT_TRUE(WriteGateArtifact(artifact, Path("svm.json")).ok());
  StatusOr<std::unique_ptr<GatePredictor>> p = GatePredictor::Load(Path("svm.json"));
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ((*p)->family(), "svm");
  EXPECT_EQ((*p)->model_id(), artifact["model_id"]);
  EXPECT_EQ((*p)->kind(), core::DatasetKind::kMannersDb);
  EXPECT_FALSE((*p)->metadata()["model"].contains("payload"));
  const Eigen::MatrixXd x = SceneFeatureMatrix(ToyDataset());
  const std::vector<double> prob = (*p)->PredictUncertainProbability(x);
  ASSERT_EQ(prob.size(), 80u);
  // The learned gate separates the toy classes (odd scenes are uncertain).
  int correct = 0;
  const std::vector<int> uncertain = (*p)->PredictUncertain(x);
  for (int s = 0; s < 80; ++s) correct += uncertain[s] == s % 2;
  EXPECT_GE(correct, 76);
  // Wrong width is refused with a reason.
  StatusOr<std::vector<double>> bad = (*p)->CheckedPredict(Eigen::MatrixXd::Zero(2, 32));
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE((*p)->PredictUncertainProbability(Eigen::MatrixXd::Zero(2, 32)).empty());
}

// The calibration field (issue 14): method and parameters fitted on
// out-of-fold predictions, the comparison and the out-of-fold quantiles;
// the served probability is calibrated, the label stays the raw rule, and
// an artifact written before the field loads and serves raw probabilities.
TEST_F(ArtifactTest, CalibrationIsStoredAndOldArtifactsLoadUncalibrated) {
  const nlohmann::json artifact = Train(GateFamily::kLr);
  ASSERT_TRUE(artifact.contains("calibration"));
  const auto& cal = artifact["calibration"];
  EXPECT_EQ(cal["method"], "platt");
  EXPECT_TRUE(cal["params"].contains("a"));
  for (const char* m : {"none", "platt", "isotonic"}) EXPECT_TRUE(cal["comparison"].contains(m)) << m;
  ASSERT_EQ(cal["oof_p_uncertain_quantiles"].size(), 101u);
  StatusOr<std::unique_ptr<GatePredictor>> calibrated = GatePredictor::FromJson(artifact);
  ASSERT_TRUE(calibrated.ok()) << calibrated.status().ToString();
  EXPECT_EQ((*calibrated)->oof_quantiles().size(), 101u);
  nlohmann::json old = artifact;
  old.erase("calibration");
  StatusOr<std::unique_ptr<GatePredictor>> raw = GatePredictor::FromJson(old);
  ASSERT_TRUE(raw.ok()) << raw.status().ToString();
  EXPECT_TRUE((*raw)->oof_quantiles().empty());
  const Eigen::MatrixXd x = SceneFeatureMatrix(ToyDataset());
  const std::vector<double> p_raw = (*raw)->PredictUncertainProbability(x);
  const std::vector<double> p_cal = (*calibrated)->PredictUncertainProbability(x);
  ASSERT_EQ(p_raw.size(), p_cal.size());
  for (size_t i = 0; i < p_raw.size(); ++i) {
    EXPECT_DOUBLE_EQ(p_cal[i], (*calibrated)->calibrator().Apply(p_raw[i]));
  }
  EXPECT_EQ((*raw)->PredictUncertain(x), (*calibrated)->PredictUncertain(x));
  // A broken calibration is refused, naming the field.
  nlohmann::json bad = artifact;
  bad["calibration"]["oof_p_uncertain_quantiles"][3] = 2.0;
  StatusOr<std::unique_ptr<GatePredictor>> r = GatePredictor::FromJson(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("oof_p_uncertain_quantiles[3]"), std::string::npos);
}

TEST_F(ArtifactTest, ConcurrentPredictionsAgree) {
  for (GateFamily f : {GateFamily::kGb, GateFamily::kMlp}) {
    StatusOr<std::unique_ptr<GatePredictor>> p = GatePredictor::FromJson(Train(f));
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    const Eigen::MatrixXd x = SceneFeatureMatrix(ToyDataset());
    const std::vector<double> want = (*p)->PredictUncertainProbability(x);
    std::vector<std::thread> threads;
    std::atomic<int> mismatches{0};
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&] {
        // Same input size as `want` (Eigen picks kernels by size, so other
        // sizes may differ in the last bit).
        for (int k = 0; k < 20; ++k) {
          if ((*p)->PredictUncertainProbability(x) != want) ++mismatches;
        }
      });
    }
    for (auto& t : threads) t.join();
    EXPECT_EQ(mismatches.load(), 0) << GateFamilyName(f);
  }
}

TEST_F(ArtifactTest, LoadErrorsAreClear) {
  EXPECT_EQ(GatePredictor::Load(Path("missing.json")).status().code(), StatusCode::kNotFound);
  WriteText(Path("corrupt.json"), "{\"artifact_type\": \"grace.gate\", ");
  EXPECT_EQ(GatePredictor::Load(Path("corrupt.json")).status().code(), StatusCode::kDataLoss);

  const nlohmann::json good = Train(GateFamily::kLr);
  ASSERT_TRUE(GatePredictor::FromJson(good).ok());
  nlohmann::json j = good;
  j["artifact_version"] = 99;
  StatusOr<std::unique_ptr<GatePredictor>> r = GatePredictor::FromJson(j);
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("99"), std::string::npos);

  j = good;
  j["artifact_type"] = "grace.autoencoder";
  EXPECT_EQ(GatePredictor::FromJson(j).status().code(), StatusCode::kFailedPrecondition);

  j = good;
  j["feature_schema"]["count"] = 32;
  EXPECT_EQ(GatePredictor::FromJson(j).status().code(), StatusCode::kInvalidArgument);

  j = good;
  j["feature_schema"]["names"][3] = "something_else";
  r = GatePredictor::FromJson(j);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("something_else"), std::string::npos);

  j = good;
  j["dataset"]["kind"] = "manners-db-plus";  // 32 features expected, schema has 29
  EXPECT_EQ(GatePredictor::FromJson(j).status().code(), StatusCode::kInvalidArgument);

  j = good;
  j["family"] = "tree";
  j["model"]["family"] = "tree";
  r = GatePredictor::FromJson(j);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("tree"), std::string::npos);

  j = good;
  j["model"]["payload"]["coefficients"] = {1.0, 2.0};
  EXPECT_EQ(GatePredictor::FromJson(j).status().code(), StatusCode::kInvalidArgument);

  j = good;
  j["model"]["scaler"].erase("scale");
  EXPECT_EQ(GatePredictor::FromJson(j).status().code(), StatusCode::kInvalidArgument);
}

TEST(DatasetHashTest, ChangesWithAnyScore) {
  data::Dataset a = ToyDataset();
  data::Dataset b = ToyDataset();
  EXPECT_EQ(DatasetHash(a), DatasetHash(b));
  b.annotations[17].scores[3] += 1;
  EXPECT_NE(DatasetHash(a), DatasetHash(b));
}

}  // namespace
}  // namespace grace::ml
