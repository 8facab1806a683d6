// The GRACE autoencoder on a small synthetic problem where the explanation
// determines the score: human score of slot a = 1 + 4 * E[a % 7], the LLM
// score carries no information. Correction with explanations must beat the
// no-explanation AE by far; explanation generation must name the category
// that set a score; the artifact must round-trip exactly.
#include <cmath>
#include <cstdio>
#include <functional>
#include <filesystem>

#include <gtest/gtest.h>

#include "common/core/explanation.h"
#include "common/ml/nn/grace_model.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/tensor_io.h"
#include "common/ml/nn/trainer.h"
#include "common/ml/nn/whatif.h"
#include "common/eval/regression_metrics.h"

namespace grace::ml {
namespace {

using eval::Rmse;
using nn::Matrix;
constexpr int kSlots = 8;  // MANNERS-DB kind

struct Toy {
  Matrix llm, human, labels;  // n x slots, n x slots, n x 7 (rows = samples)
};

Toy MakeToy(int n, uint64_t seed) {
  nn::Rng rng(seed);
  Toy t{Matrix(n, kSlots), Matrix(n, kSlots), Matrix(n, core::kCategoryCount)};
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < core::kCategoryCount; ++k) t.labels(i, k) = static_cast<float>(rng() % 3) * 0.5f;
    for (int a = 0; a < kSlots; ++a) {
      t.human(i, a) = 1.0f + 4.0f * t.labels(i, a % core::kCategoryCount);
      t.llm(i, a) = 3.0f + nn::UniformFloat(rng, 0.5f);
    }
  }
  return t;
}

nn::AeSamples GraceSamples(const Toy& t) {
  const int n = static_cast<int>(t.llm.rows());
  nn::AeSamples s;
  s.cond.resize(1, 2 * n);
  s.s_in.resize(kSlots, 2 * n);
  s.e_in.resize(core::kCategoryCount, 2 * n);
  s.s_target.resize(kSlots, 2 * n);
  s.e_target.resize(core::kCategoryCount, 2 * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXf human = (t.human.row(i).transpose().array() - 1.0f) / 4.0f;
    const Eigen::VectorXf llm = (t.llm.row(i).transpose().array() - 1.0f) / 4.0f;
    for (int c = 0; c < 2; ++c) {
      const int col = 2 * i + c;
      s.cond(0, col) = static_cast<float>(c);
      s.s_in.col(col) = c == 0 ? llm : human;
      s.e_in.col(col) = c == 0 ? Eigen::VectorXf(t.labels.row(i).transpose())
                               : Eigen::VectorXf::Constant(core::kCategoryCount, 0.5f);
      s.s_target.col(col) = human;
      s.e_target.col(col) = t.labels.row(i).transpose();
    }
  }
  return s;
}

nn::AeSamples AeOnlySamples(const Toy& t) {
  nn::AeSamples s;
  s.s_in = ((t.llm.transpose().array() - 1.0f) / 4.0f).matrix();
  s.s_target = ((t.human.transpose().array() - 1.0f) / 4.0f).matrix();
  s.cond.resize(1, s.s_in.cols());
  s.e_in.resize(core::kCategoryCount, s.s_in.cols());
  s.e_target = s.e_in;
  return s;
}

nn::TrainOptions FastOptions() {
  nn::TrainOptions o;
  o.max_epochs = 40;
  o.seed = 7;
  return o;
}

double CorrectionRmse(const GraceModel& m, const Toy& t) {
  const auto out = m.Correct(t.llm, t.labels);
  std::vector<double> truth, pred;
  for (Eigen::Index i = 0; i < t.human.size(); ++i) {
    truth.push_back(t.human.data()[i]);
    pred.push_back(out.scores.data()[i]);
  }
  return Rmse(truth, pred);
}

class GraceToyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Toy train = MakeToy(600, 1), val = MakeToy(150, 2);
    nn::Rng rng(3);
    nn::AeConfig grace_config;
    grace_config.slots = kSlots;
    nn::Autoencoder grace(grace_config);
    grace.InitTorchDefault(rng);
    const auto report = nn::Train(grace, GraceSamples(train), GraceSamples(val), FastOptions());
    grace_ = GraceModel::FromTrained(core::DatasetKind::kMannersDb, std::move(grace),
                                     {{"model_id", "toy-grace"}, {"variant", "grace"},
                                      {"training", report.ToJson()}})
                 .release();
    nn::AeConfig ae_config = grace_config;
    ae_config.explanations = false;
    nn::Autoencoder ae(ae_config);
    ae.InitTorchDefault(rng);
    nn::Train(ae, AeOnlySamples(train), AeOnlySamples(val), FastOptions());
    ae_ = GraceModel::FromTrained(core::DatasetKind::kMannersDb, std::move(ae),
                                  {{"model_id", "toy-ae"}, {"variant", "ae"}})
              .release();
  }
  static void TearDownTestSuite() {
    delete grace_;
    delete ae_;
  }
  static GraceModel* grace_;
  static GraceModel* ae_;
};
GraceModel* GraceToyTest::grace_ = nullptr;
GraceModel* GraceToyTest::ae_ = nullptr;

TEST_F(GraceToyTest, ExplanationsMakeCorrectionFarBetterThanPlainAe) {
  const Toy test = MakeToy(200, 99);
  const double grace_rmse = CorrectionRmse(*grace_, test);
  const double ae_rmse = CorrectionRmse(*ae_, test);
  // Human scores have std ~1.63 and the LLM score says nothing: the AE can
  // only learn the mean; GRACE reads the score off the explanation.
  EXPECT_GT(ae_rmse, 1.4);
  EXPECT_LT(grace_rmse, 0.35);
  EXPECT_LT(grace_rmse, ae_rmse / 4);
}

TEST_F(GraceToyTest, ExplanationGenerationRecoversTheDeterminingCategory) {
  for (int k = 0; k < core::kCategoryCount; ++k) {
    for (int pole : {-1, +1}) {
      Matrix human = Matrix::Constant(1, kSlots, 3.0f);
      for (int a = 0; a < kSlots; ++a)
        if (a % core::kCategoryCount == k) human(0, a) = pole > 0 ? 5.0f : 1.0f;
      const auto out = grace_->Explain(human);
      ASSERT_EQ(out.explanations.cols(), core::kCategoryCount);
      std::array<double, core::kCategoryCount> e;
      for (int c = 0; c < core::kCategoryCount; ++c) e[c] = out.explanations(0, c);
      const auto reading = core::ReadExplanation(e);
      EXPECT_EQ(static_cast<int>(reading[0].category), k) << "pole " << pole;
      EXPECT_EQ(reading[0].pole, pole) << "category " << k;
      EXPECT_GT(reading[0].probability, 0.8);
    }
  }
}

TEST_F(GraceToyTest, ArtifactRoundTripGivesIdenticalOutputs) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("grace_model_test_" + std::to_string(::getpid()) + ".json")).string();
  ASSERT_TRUE(grace_->Save(path).ok());
  auto loaded = GraceModel::Load(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  const GraceModel& m = **loaded;
  EXPECT_EQ(m.model_id(), "toy-grace");
  EXPECT_EQ(m.kind(), core::DatasetKind::kMannersDb);
  EXPECT_EQ(m.slot_count(), kSlots);
  EXPECT_EQ(m.metadata()["architecture"]["branch_width"], 64);
  EXPECT_EQ(m.metadata()["actions"].size(), 8u);
  EXPECT_EQ(m.metadata()["categories"].size(), 7u);
  EXPECT_FALSE(m.metadata().contains("weights"));
  const Toy t = MakeToy(20, 5);
  const auto a = grace_->Correct(t.llm, t.labels), b = m.Correct(t.llm, t.labels);
  EXPECT_EQ(a.scores, b.scores);
  EXPECT_EQ(a.explanations, b.explanations);
  const auto c = grace_->Explain(t.human), d = m.Explain(t.human);
  EXPECT_EQ(c.explanations, d.explanations);
  EXPECT_TRUE((a.scores.array() >= 1.0f).all() && (a.scores.array() <= 5.0f).all());
}

// Serving batches again (issue 14, point 4): a scene's outputs are the same
// bits alone and at every position of batches of every size, because
// inference runs on the position-independent products (Dense::Infer).
TEST_F(GraceToyTest, BatchedScenesGetTheBitsTheyGetAlone) {
  const Toy t = MakeToy(37, 11);
  std::vector<GraceModel::Output> alone, explained;
  for (Eigen::Index i = 0; i < t.llm.rows(); ++i) {
    alone.push_back(grace_->CorrectScenes(t.llm.row(i), t.labels.row(i)));
    explained.push_back(grace_->ExplainScenes(t.human.row(i)));
  }
  for (Eigen::Index n : {2, 3, 5, 8, 9, 17, 37}) {
    for (Eigen::Index start = 0; start + n <= t.llm.rows(); start += n) {
      const auto batch = grace_->CorrectScenes(t.llm.middleRows(start, n), t.labels.middleRows(start, n));
      const auto expl = grace_->ExplainScenes(t.human.middleRows(start, n));
      ASSERT_EQ(batch.scores.rows(), n);
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto& a = alone[static_cast<size_t>(start + i)];
        EXPECT_TRUE((batch.scores.row(i).array() == a.scores.row(0).array()).all()) << "n " << n << " row " << i;
        EXPECT_TRUE((batch.explanations.row(i).array() == a.explanations.row(0).array()).all()) << "n " << n;
        EXPECT_TRUE((expl.explanations.row(i).array() == explained[static_cast<size_t>(start + i)].explanations.row(0).array()).all())
            << "explain n " << n << " row " << i;
      }
    }
  }
}

TEST_F(GraceToyTest, WrongColumnCountGivesEmptyOutput) {
  const auto out = grace_->Correct(Matrix::Constant(2, 9, 3.0f), Matrix::Constant(2, 7, 0.5f));
  EXPECT_EQ(out.scores.size(), 0);
}

// Value of information on the toy (common/ml/nn/whatif.h): the human_state
// category sets two slots (0 and 7), every other category one, and the LLM
// says nothing, so asking about human_state changes the scores most.
TEST_F(GraceToyTest, WhatifRanksTheCategoryThatMovesMostScoresFirst) {
  const Matrix llm = Matrix::Constant(1, kSlots, 3.2f);
  const Matrix unknown = Matrix::Constant(1, core::kCategoryCount, 0.5f);
  const auto results = Whatif(*grace_, llm, unknown);
  ASSERT_EQ(results.size(), 1u);
  const WhatifResult& r = results[0];
  ASSERT_EQ(r.questions.size(), 7u);
  EXPECT_EQ(r.questions[0].category, core::Category::kHumanState);
  for (size_t k = 1; k < r.questions.size(); ++k) {
    EXPECT_GE(r.questions[k - 1].expected_change, r.questions[k].expected_change);
  }
  for (const WhatifQuestion& q : r.questions) {
    const int c = static_cast<int>(q.category);
    EXPECT_EQ(q.answers[0].pole, core::QuestionFor(q.category).yes_pole);
    EXPECT_EQ(q.answers[1].pole, -q.answers[0].pole);
    EXPECT_NEAR(q.answers[0].probability + q.answers[1].probability, 1.0, 1e-9);
    EXPECT_GT(q.expected_change, 0.3) << c;
    // The answer sets its slot's score: +1 pole -> 5, -1 pole -> 1.
    for (const WhatifAnswer& a : q.answers) {
      EXPECT_NEAR(a.scores(c), a.pole > 0 ? 5.0 : 1.0, 0.6) << "category " << c << " pole " << a.pole;
    }
  }
  // The same as a correction with the answer given.
  Matrix with_answer = unknown;
  with_answer(0, 3) = 1.0f;
  const auto corrected = grace_->Correct(llm, with_answer);
  for (const WhatifQuestion& q : r.questions) {
    if (q.category != core::Category::kWorkingArea) continue;
    const WhatifAnswer& big = q.answers[0].pole > 0 ? q.answers[0] : q.answers[1];
    EXPECT_LT((big.scores - corrected.scores.row(0)).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST_F(GraceToyTest, WhatifAsksOnlyWhatIsNotAnswered) {
  Matrix llm = Matrix::Constant(2, kSlots, 3.0f);
  Matrix known = Matrix::Constant(2, core::kCategoryCount, 0.5f);
  known(0, 0) = 0.0f;  // busy
  known(1, 2) = 1.0f;
  known(1, 5) = 0.0f;
  const auto results = Whatif(*grace_, llm, known);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0].questions.size(), 6u);
  EXPECT_EQ(results[1].questions.size(), 5u);
  for (const auto& q : results[0].questions) EXPECT_NE(q.category, core::Category::kHumanState);
  // The known answer is already in the current scores.
  EXPECT_NEAR(results[0].current(0), 1.0, 0.6);
  // Alone or beside another scene: the same questions.
  const auto alone = Whatif(*grace_, llm.row(1), known.row(1));
  ASSERT_EQ(alone.size(), 1u);
  for (size_t k = 0; k < alone[0].questions.size(); ++k) {
    EXPECT_EQ(alone[0].questions[k].category, results[1].questions[k].category);
    EXPECT_EQ(alone[0].questions[k].expected_change, results[1].questions[k].expected_change);
  }
  EXPECT_TRUE(Whatif(*grace_, Matrix::Constant(1, 9, 3.0f), known.row(0)).empty());
}

// Whatif runs all scenes' rows as one correction: every scene's current
// scores, answer scores, probabilities and expected changes are the bits
// one correction per scene gives (WhatifScene; the kernel is position
// independent), at every batch size and place, for scenes with 0..7 open
// categories, across the kWhatifScenesPerPass boundary. And WhatifScene is
// the correction of its hand-built rows.
TEST_F(GraceToyTest, WhatifOfABatchIsBitIdenticalToOneSceneAtATime) {
  const Toy t = MakeToy(static_cast<int>(kWhatifScenesPerPass) + 41, 17);
  Matrix known = t.labels;
  for (int c = 0; c < core::kCategoryCount; ++c) known(0, c) = 0.5f;  // all 7 open: 15 rows
  for (int c = 0; c < core::kCategoryCount; ++c) known(1, c) = 0.0f;  // none open: 1 row
  std::vector<WhatifResult> alone;
  for (Eigen::Index i = 0; i < t.llm.rows(); ++i) {
    AskedMask asked;
    for (int c = 0; c < core::kCategoryCount; ++c) asked[static_cast<size_t>(c)] = IsAnswered(known(i, c));
    alone.push_back(WhatifScene(*grace_, t.llm.row(i), known.row(i), asked));
    ASSERT_EQ(alone.back().current.size(), kSlots);
  }
  // Scene 0 by hand: row 0 what is known, then yes / no per category.
  {
    Matrix scores = t.llm.row(0).replicate(15, 1), labels = known.row(0).replicate(15, 1);
    for (int c = 0; c < core::kCategoryCount; ++c) {
      const int yes = core::QuestionFor(static_cast<core::Category>(c)).yes_pole;
      labels(1 + 2 * c, c) = static_cast<float>(core::EncodeLabel(yes));
      labels(2 + 2 * c, c) = static_cast<float>(core::EncodeLabel(-yes));
    }
    const auto out = grace_->Correct(scores, labels);
    ASSERT_EQ(out.scores.rows(), 15);
    EXPECT_TRUE((alone[0].current.array() == out.scores.row(0).array()).all());
    ASSERT_EQ(alone[0].questions.size(), 7u);
    for (const WhatifQuestion& q : alone[0].questions) {
      const int c = static_cast<int>(q.category);
      for (int a = 0; a < 2; ++a) {
        EXPECT_TRUE((q.answers[static_cast<size_t>(a)].scores.array() == out.scores.row(1 + 2 * c + a).array()).all())
            << "category " << c << " answer " << a;
      }
    }
  }
  EXPECT_TRUE(alone[1].questions.empty());
  for (Eigen::Index n : {Eigen::Index{1}, Eigen::Index{2}, Eigen::Index{3}, Eigen::Index{7}, Eigen::Index{16},
                         Eigen::Index{41}, Eigen::Index{kWhatifScenesPerPass + 41}}) {
    for (Eigen::Index start = 0; start + n <= t.llm.rows(); start += n) {
      const auto batch = Whatif(*grace_, t.llm.middleRows(start, n), known.middleRows(start, n));
      ASSERT_EQ(batch.size(), static_cast<size_t>(n));
      for (Eigen::Index i = 0; i < n; ++i) {
        const WhatifResult& a = alone[static_cast<size_t>(start + i)];
        const WhatifResult& b = batch[static_cast<size_t>(i)];
        const std::string where = "n " + std::to_string(n) + " scene " + std::to_string(start + i);
        EXPECT_TRUE((a.current.array() == b.current.array()).all()) << where;
        ASSERT_EQ(a.questions.size(), b.questions.size()) << where;
        for (size_t k = 0; k < a.questions.size(); ++k) {
          const WhatifQuestion &qa = a.questions[k], &qb = b.questions[k];
          EXPECT_EQ(qa.category, qb.category) << where;
          EXPECT_EQ(qa.expected_change, qb.expected_change) << where;
          EXPECT_EQ(qa.expected_squared_change, qb.expected_squared_change) << where;
          EXPECT_EQ(qa.p_neither, qb.p_neither) << where;
          for (size_t x = 0; x < 2; ++x) {
            EXPECT_EQ(qa.answers[x].pole, qb.answers[x].pole) << where;
            EXPECT_EQ(qa.answers[x].probability, qb.answers[x].probability) << where;
            EXPECT_TRUE((qa.answers[x].scores.array() == qb.answers[x].scores.array()).all()) << where << " k " << k;
          }
        }
      }
    }
  }
}

// Calibrated answer probabilities and the squared criterion: a category
// whose question is nearly always answered "neither" is worth little
// whatever its answers would do, and the squared criterion ranks by
// sum_a p_a MSE(s_a - s_now).
TEST_F(GraceToyTest, WhatifWeighsAnswersByTheirCalibratedProbabilities) {
  const Matrix llm = Matrix::Constant(1, kSlots, 3.2f);
  const Eigen::RowVectorXf unknown = Eigen::RowVectorXf::Constant(core::kCategoryCount, 0.5f);
  const AskedMask none{};
  // The old entry point and the options with the head's rule agree exactly.
  const WhatifResult old_rule = WhatifScene(*grace_, llm.row(0), unknown, none, 0.02);
  WhatifOptions head;
  const WhatifResult with_options = WhatifScene(*grace_, llm.row(0), unknown, none, head);
  ASSERT_EQ(old_rule.questions.size(), 7u);
  for (size_t k = 0; k < 7; ++k) {
    EXPECT_EQ(old_rule.questions[k].category, with_options.questions[k].category);
    EXPECT_EQ(old_rule.questions[k].expected_change, with_options.questions[k].expected_change);
    EXPECT_EQ(old_rule.questions[k].p_neither, 0.0);
  }
  ASSERT_EQ(old_rule.questions[0].category, core::Category::kHumanState);
  // Three outcomes equally likely for every category but human_state, which
  // is (almost) never named.
  AnswerCalibration cal;
  cal.method = AnswerCalibrationMethod::kThreeWay;
  cal.w_positive[0] = {-20, 0, 0};
  cal.w_negative[0] = {-20, 0, 0};
  for (WhatifOptions o : {WhatifOptions{0.02, &cal, VoiCriterion::kExpectedChange},
                          WhatifOptions{0.02, &cal, VoiCriterion::kExpectedSquaredChange}}) {
    const WhatifResult r = WhatifScene(*grace_, llm.row(0), unknown, none, o);
    ASSERT_EQ(r.questions.size(), 7u);
    EXPECT_EQ(r.questions.back().category, core::Category::kHumanState);
    EXPECT_GT(r.questions.back().p_neither, 0.999);
    for (size_t k = 0; k < r.questions.size(); ++k) {
      const WhatifQuestion& q = r.questions[k];
      double change = 0, squared = 0;
      for (const WhatifAnswer& a : q.answers) {
        const double ms = static_cast<double>((a.scores - r.current).squaredNorm()) / kSlots;
        change += a.probability * std::sqrt(ms);
        squared += a.probability * ms;
      }
      EXPECT_NEAR(q.expected_change, change, 1e-9);
      EXPECT_NEAR(q.expected_squared_change, squared, 1e-9);
      EXPECT_NEAR(q.answers[0].probability + q.answers[1].probability + q.p_neither, 1.0, 1e-9);
      if (k > 0) {
        const WhatifQuestion& prev = r.questions[k - 1];
        if (o.criterion == VoiCriterion::kExpectedSquaredChange) {
          EXPECT_GE(prev.expected_squared_change, q.expected_squared_change);
        } else {
          EXPECT_GE(prev.expected_change, q.expected_change);
        }
      }
    }
  }
}

TEST(GraceModelLoadTest, Errors) {
  EXPECT_EQ(GraceModel::Load("/nonexistent/model.json").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(GraceModel::FromJson({{"format", "other"}}).status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(GraceModel::FromJson({{"format", kGraceArtifactFormat}, {"version", 99}}).status().code(),
            StatusCode::kFailedPrecondition);
}

// Every type or shape error in an artifact is a Status (DataLoss or
// FailedPrecondition), never an exception: "format": 3 or a shape holding a
// string used to throw nlohmann::json::type_error out of Load, aborting
// grace-autoencoder with exit code 134 (and a SIGHUP with such a file would
// have killed a serving process).
TEST_F(GraceToyTest, EveryMalformedArtifactIsAStatusNotAnException) {
  const nlohmann::json good = grace_->ToJson();
  ASSERT_TRUE(GraceModel::FromJson(good).ok());
  using Edit = std::function<void(nlohmann::json&)>;
  const auto tensors = [](nlohmann::json& j) -> nlohmann::json& { return j["weights"]["tensors"]; };
  const std::vector<std::pair<std::string, Edit>> edits = {
      {"format number", [](auto& j) { j["format"] = 3; }},
      {"version string", [](auto& j) { j["version"] = "1"; }},
      {"dataset_kind number", [](auto& j) { j["dataset_kind"] = 5; }},
      {"model_id number", [](auto& j) { j["model_id"] = 5; }},
      {"variant object", [](auto& j) { j["variant"] = nlohmann::json::object(); }},
      {"architecture string", [](auto& j) { j["architecture"] = "x"; }},
      {"slots string", [](auto& j) { j["architecture"]["slots"] = "8"; }},
      {"encoder strings", [](auto& j) { j["architecture"]["encoder"] = {"a"}; }},
      {"encoder huge", [](auto& j) { j["architecture"]["encoder"] = {1 << 30}; }},
      {"encoder zero", [](auto& j) { j["architecture"]["encoder"] = {0}; }},
      {"latent negative", [](auto& j) { j["architecture"]["latent"] = -4; }},
      {"alpha string", [](auto& j) { j["architecture"]["alpha"] = "high"; }},
      {"encoder width not the tensors'", [](auto& j) { j["architecture"]["encoder"][0] = 65; }},
      {"weights number", [](auto& j) { j["weights"] = 5; }},
      {"encoding number", [](auto& j) { j["weights"]["encoding"] = 1; }},
      {"tensors object", [&](auto& j) { tensors(j) = nlohmann::json::object(); }},
      {"tensor number", [&](auto& j) { tensors(j)[0] = 5; }},
      {"tensor name number", [&](auto& j) { tensors(j)[0]["name"] = 7; }},
      {"shape string", [&](auto& j) { tensors(j)[0]["shape"] = {"a", 2}; }},
      {"shape short", [&](auto& j) { tensors(j)[0]["shape"] = {64}; }},
      {"shape float", [&](auto& j) { tensors(j)[0]["shape"] = {64.5, 8}; }},
      {"data number", [&](auto& j) { tensors(j)[0]["data"] = 7; }},
      {"data not base64", [&](auto& j) { tensors(j)[0]["data"] = "!!!!"; }},
  };
  for (const auto& [what, edit] : edits) {
    nlohmann::json bad = good;
    edit(bad);
    StatusOr<std::unique_ptr<GraceModel>> loaded = Internal("unset");
    EXPECT_NO_THROW(loaded = GraceModel::FromJson(bad)) << what;
    EXPECT_FALSE(loaded.ok()) << what;
    EXPECT_TRUE(loaded.status().code() == StatusCode::kDataLoss ||
                loaded.status().code() == StatusCode::kFailedPrecondition)
        << what << ": " << loaded.status().ToString();
  }
}

TEST_F(GraceToyTest, NanWeightsAreRefused) {
  nlohmann::json bad = grace_->ToJson();
  auto& t = bad["weights"]["tensors"][0];
  const int rows = t["shape"][0].get<int>(), cols = t["shape"][1].get<int>();
  std::vector<float> values(static_cast<size_t>(rows) * cols, 0.5f);
  values[3] = std::nanf("");
  t["data"] = nn::Base64Encode(reinterpret_cast<const unsigned char*>(values.data()), values.size() * sizeof(float));
  const auto loaded = GraceModel::FromJson(bad);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(loaded.status().message().find("element 3"), std::string::npos) << loaded.status().message();
  EXPECT_NE(loaded.status().message().find("finite"), std::string::npos) << loaded.status().message();
}

}  // namespace
}  // namespace grace::ml
