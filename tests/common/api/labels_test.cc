// CanonicalLabels, StatusToProto and StatusFromProto (common/api/convert.h); the other
// conversions of convert.h are tested in tests/common/llm/convert_test.cc.
#include <gtest/gtest.h>

#include "common/api/convert.h"

namespace grace::api {
namespace {

using Labels = google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>;

Labels OneLabel(grace::v1::ExplanationCategory category, double value, double probability) {
  Labels labels;
  auto* l = labels.Add();
  l->set_category(category);
  l->set_value(value);
  l->set_probability(probability);
  return labels;
}

TEST(CanonicalLabels, FromValueWritesAllSevenAndIgnoresAGivenProbability) {
  Labels out;
  ASSERT_TRUE(CanonicalLabels(OneLabel(grace::v1::EXPLANATION_CATEGORY_CROWD, 0.0, 0.6), "explanation.labels",
                              LabelProbability::kFromValue, &out)
                  .ok());
  ASSERT_EQ(out.size(), 7);
  EXPECT_EQ(out[6].category(), grace::v1::EXPLANATION_CATEGORY_CROWD);
  EXPECT_EQ(out[6].pole(), grace::v1::POLE_NEGATIVE);
  EXPECT_DOUBLE_EQ(out[6].probability(), 1.0);
  EXPECT_DOUBLE_EQ(out[0].value(), 0.5);  // not mentioned
  EXPECT_EQ(out[0].pole(), grace::v1::POLE_NEUTRAL);
  EXPECT_DOUBLE_EQ(out[0].probability(), 0.5);
}

TEST(CanonicalLabels, KeepGivenKeepsALabellersConfidence) {
  Labels out;
  ASSERT_TRUE(CanonicalLabels(OneLabel(grace::v1::EXPLANATION_CATEGORY_ROBOT_PROXIMITY, 0.0, 0.8), "l",
                              LabelProbability::kKeepGiven, &out)
                  .ok());
  ASSERT_EQ(out.size(), 7);
  EXPECT_DOUBLE_EQ(out[5].probability(), 0.8);
  EXPECT_DOUBLE_EQ(out[4].probability(), 0.5);
  // Without a probability the value's own is used.
  ASSERT_TRUE(CanonicalLabels(OneLabel(grace::v1::EXPLANATION_CATEGORY_SAFETY, 0.9, 0.0), "l",
                              LabelProbability::kKeepGiven, &out)
                  .ok());
  EXPECT_DOUBLE_EQ(out[1].probability(), 0.9);
}

TEST(CanonicalLabels, BadLabelsKeepLabelsFromProtosMessages) {
  Labels out;
  const Status s = CanonicalLabels(OneLabel(grace::v1::EXPLANATION_CATEGORY_SAFETY, 2.0, 0.0), "explanation.labels",
                                   LabelProbability::kFromValue, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("explanation.labels[0].value (safety) is 2"), std::string::npos) << s.message();
}

TEST(StatusToProto, KeepsCodeAndMessage) {
  grace::v1::ItemError error;
  StatusToProto(FailedPrecondition("autoencoder model m: wrong kind"), &error);
  EXPECT_EQ(error.code(), 9);
  EXPECT_EQ(error.message(), "autoencoder model m: wrong kind");
  const Status back = StatusFromProto(error);
  EXPECT_EQ(back.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(back.message(), "autoencoder model m: wrong kind");
  EXPECT_TRUE(StatusFromProto(grace::v1::ItemError()).ok());
  error.set_code(99);
  EXPECT_EQ(StatusFromProto(error).code(), StatusCode::kUnknown);
}

}  // namespace
}  // namespace grace::api
