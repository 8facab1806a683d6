#include "common/api/convert.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace grace::api {
namespace {

using ::testing::HasSubstr;

grace::v1::Scene ValidSceneProto() {
  grace::v1::Scene p;
  p.set_scene_id("250");
  // A circle scene with one person (MANNERS-DB stamp 250).
  const double f[29] = {1, 0, 1, 0, 50, 50, 0, 0, 2.233042, 3.44665, 50, 50, 318.7493, 1000, 1000,
                        164.7493, 0, 0, 0, 0, 0, 0, 0, 50, 0, 50, 0, 0, 2};
  for (double v : f) p.add_features(v);
  return p;
}

TEST(ConvertTest, SceneByListRoundTrips) {
  auto scene = SceneFromProto(ValidSceneProto(), "scenes[0]");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->id, "250");
  EXPECT_DOUBLE_EQ(scene->features[8], 2.233042);
  grace::v1::Scene back;
  SceneToProto(*scene, &back);
  EXPECT_EQ(back.SerializeAsString(), ValidSceneProto().SerializeAsString());
}

TEST(ConvertTest, SceneByNameAcceptsColumnsAndKeys) {
  grace::v1::Scene list = ValidSceneProto();
  grace::v1::Scene named;
  named.set_scene_id("x");
  for (int i = 0; i < core::kSceneFeatureCount; ++i) {
    const auto& spec = core::SceneFeatures()[i];
    (*named.mutable_features_by_name())[std::string(i % 2 ? spec.column : spec.key)] = list.features(i);
  }
  auto scene = SceneFromProto(named, "scenes[1]");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  for (int i = 0; i < core::kSceneFeatureCount; ++i) EXPECT_EQ(scene->features[i], list.features(i));
}

TEST(ConvertTest, SceneErrorsNameTheField) {
  grace::v1::Scene p = ValidSceneProto();
  p.add_features(1.0);
  auto s = SceneFromProto(p, "scenes[2]");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("scenes[2].features"));
  EXPECT_THAT(s.status().message(), HasSubstr("30"));

  p = ValidSceneProto();
  p.set_features(9, std::nan(""));
  s = SceneFromProto(p, "scenes[4]");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("scenes[4].features[9] (distance_to_closest_human)"));
  // The unvalidated form lets normalised features through.
  EXPECT_TRUE(SceneFromProtoUnvalidated(p, "scenes[4]").ok());

  p = ValidSceneProto();
  (*p.mutable_features_by_name())["number_of_people"] = 1;
  s = SceneFromProto(p, "scenes[5]");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("not both"));

  grace::v1::Scene named;
  (*named.mutable_features_by_name())["number_of_persons"] = 1;
  s = SceneFromProto(named, "scenes[6]");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("unknown feature 'number_of_persons'"));

  named.clear_features_by_name();
  (*named.mutable_features_by_name())["number_of_people"] = 1;
  s = SceneFromProto(named, "scenes[7]");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("missing 'using_circle'"));

  p = ValidSceneProto();
  p.set_robot(static_cast<grace::v1::Robot>(7));
  s = SceneFromProto(p, "scenes[8]");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("scenes[8].robot"));
}

TEST(ConvertTest, Actions) {
  for (core::Action a : core::AllActions()) {
    auto back = ActionFromProto(ActionToProto(a), "actions[0]");
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, a);
  }
  EXPECT_EQ(ActionToProto(core::Action::kCarryDrinks), grace::v1::ACTION_CARRY_DRINKS);
  auto bad = ActionFromProto(0, "actions[3]");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("actions[3]"));
  EXPECT_FALSE(ActionFromProto(42, "actions[0]").ok());
}

TEST(ConvertTest, LabelsRoundTripAndDefaults) {
  core::Labels labels = core::NeutralLabels();
  labels[1] = 0.0;
  labels[5] = 0.8;
  google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel> proto;
  LabelsToProto(labels, std::nullopt, &proto);
  ASSERT_EQ(proto.size(), 7);
  EXPECT_EQ(proto[1].category(), grace::v1::EXPLANATION_CATEGORY_SAFETY);
  EXPECT_EQ(proto[1].pole(), grace::v1::POLE_NEGATIVE);
  EXPECT_EQ(proto[5].pole(), grace::v1::POLE_POSITIVE);
  EXPECT_DOUBLE_EQ(proto[5].probability(), 0.8);
  EXPECT_EQ(proto[0].pole(), grace::v1::POLE_NEUTRAL);
  auto back = LabelsFromProto(proto, "explanation.labels");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, labels);

  // Only some categories, one given by pole alone.
  google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel> partial;
  auto* l = partial.Add();
  l->set_category(grace::v1::EXPLANATION_CATEGORY_CROWD);
  l->set_pole(grace::v1::POLE_POSITIVE);
  auto read = LabelsFromProto(partial, "labels");
  ASSERT_TRUE(read.ok());
  EXPECT_EQ((*read)[6], 1.0);
  EXPECT_EQ((*read)[0], 0.5);
}

TEST(ConvertTest, LabelErrors) {
  google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel> p;
  auto* a = p.Add();
  a->set_category(grace::v1::EXPLANATION_CATEGORY_SAFETY);
  a->set_value(0.9);
  a->set_pole(grace::v1::POLE_NEGATIVE);
  auto r = LabelsFromProto(p, "explanation.labels");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("explanation.labels[0]"));

  a->set_pole(grace::v1::POLE_UNSPECIFIED);
  auto* b = p.Add();
  b->set_category(grace::v1::EXPLANATION_CATEGORY_SAFETY);
  r = LabelsFromProto(p, "labels");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("labels[1]: category safety given twice"));

  p.RemoveLast();
  a->set_value(1.5);
  r = LabelsFromProto(p, "labels");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("labels[0].value (safety)"));

  a->set_value(0.5);
  a->set_category(grace::v1::EXPLANATION_CATEGORY_UNSPECIFIED);
  EXPECT_FALSE(LabelsFromProto(p, "labels").ok());
}

}  // namespace
}  // namespace grace::api
