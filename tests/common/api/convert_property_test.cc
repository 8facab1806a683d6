// Property tests of the proto <-> core conversions: for many seeded random
// valid scenes and label sets, core -> proto -> wire bytes -> proto -> core
// gives back exactly what went in (bit for bit: a double that loses a digit
// shows), the by-name form of a scene (keys or column names, any order)
// reads as the list form, and CanonicalLabels is idempotent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>

#include "common/api/convert.h"
#include "tests/common/core/random_scene.h"

namespace grace::api {
namespace {

using core::proptest::PropertySeed;
using core::proptest::RandomScene;

constexpr int kCases = 2000;

// Equal as bits, so that -0.0 vs 0.0 or a last-digit change fails.
bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <typename M>
M ThroughTheWire(const M& message) {
  std::string bytes;
  EXPECT_TRUE(message.SerializeToString(&bytes));
  M back;
  EXPECT_TRUE(back.ParseFromString(bytes));
  return back;
}

TEST(ConvertProperty, SceneRoundTripsThroughProtoAndWire) {
  std::mt19937_64 rng(PropertySeed());
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed()) + " case " + std::to_string(c));
    const core::Scene scene = RandomScene(rng, "scene-" + std::to_string(c));
    ASSERT_TRUE(core::ValidateScene(scene).ok()) << core::ValidateScene(scene).ToString();
    grace::v1::Scene proto;
    SceneToProto(scene, &proto);
    auto back = SceneFromProto(ThroughTheWire(proto), "scenes[0]");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->id, scene.id);
    EXPECT_EQ(back->robot, scene.robot);
    for (int i = 0; i < core::kSceneFeatureCount; ++i) {
      EXPECT_TRUE(SameBits(back->features[i], scene.features[i]))
          << "feature " << i << ": " << scene.features[i] << " came back " << back->features[i];
    }
    // Written again, the same bytes.
    grace::v1::Scene again;
    SceneToProto(*back, &again);
    EXPECT_EQ(again.SerializeAsString(), proto.SerializeAsString());
  }
}

TEST(ConvertProperty, SceneByNameInAnyOrderReadsAsTheList) {
  std::mt19937_64 rng(PropertySeed() + 1);
  for (int c = 0; c < kCases / 4; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed() + 1) + " case " + std::to_string(c));
    const core::Scene scene = RandomScene(rng);
    grace::v1::Scene named;
    named.set_scene_id(scene.id);
    named.set_robot(RobotToProto(scene.robot));
    std::vector<int> order(core::kSceneFeatureCount);
    for (int i = 0; i < core::kSceneFeatureCount; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    for (int i : order) {
      const auto& spec = core::SceneFeatures()[i];
      (*named.mutable_features_by_name())[std::string(rng() % 2 ? spec.column : spec.key)] = scene.features[i];
    }
    auto back = SceneFromProto(ThroughTheWire(named), "scenes[0]");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    for (int i = 0; i < core::kSceneFeatureCount; ++i) EXPECT_TRUE(SameBits(back->features[i], scene.features[i])) << i;
  }
}

core::Labels RandomLabels(std::mt19937_64& rng) {
  core::Labels labels;
  for (double& v : labels) {
    switch (rng() % 4) {
      case 0:  // the three encoded poles exactly, as the labellers write them
        v = core::EncodeLabel(static_cast<int>(rng() % 3) - 1);
        break;
      default:
        v = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    }
  }
  return labels;
}

TEST(ConvertProperty, LabelsRoundTripWithAndWithoutProbabilities) {
  std::mt19937_64 rng(PropertySeed() + 2);
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed() + 2) + " case " + std::to_string(c));
    const core::Labels labels = RandomLabels(rng);
    std::array<double, core::kCategoryCount> probability;
    for (double& p : probability) p = std::uniform_real_distribution<double>(0.5, 1.0)(rng);
    const bool with_probability = rng() % 2;
    grace::v1::Explanation proto;
    LabelsToProto(labels, with_probability ? std::optional(std::span<const double, 7>(probability)) : std::nullopt,
                  proto.mutable_labels());
    ASSERT_EQ(proto.labels_size(), core::kCategoryCount);
    const grace::v1::Explanation wire = ThroughTheWire(proto);
    auto back = LabelsFromProto(wire.labels(), "explanation.labels");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    for (int i = 0; i < core::kCategoryCount; ++i) {
      EXPECT_TRUE(SameBits((*back)[i], labels[i])) << "category " << i << ": " << labels[i] << " came back "
                                                   << (*back)[i];
      EXPECT_EQ(wire.labels(i).pole(), PoleOf(labels[i])) << i;
      const double want_p = with_probability ? probability[i] : std::max(labels[i], 1 - labels[i]);
      EXPECT_TRUE(SameBits(wire.labels(i).probability(), want_p)) << i;
    }
    // The canonical form of a canonical list is itself, whichever
    // probability rule, and a shuffled list canonicalises to the same.
    grace::v1::Explanation shuffled = wire;
    std::shuffle(shuffled.mutable_labels()->begin(), shuffled.mutable_labels()->end(), rng);
    for (LabelProbability rule : {LabelProbability::kFromValue, LabelProbability::kKeepGiven}) {
      grace::v1::Explanation once, twice, from_shuffled;
      ASSERT_TRUE(CanonicalLabels(wire.labels(), "labels", rule, once.mutable_labels()).ok());
      ASSERT_TRUE(CanonicalLabels(once.labels(), "labels", rule, twice.mutable_labels()).ok());
      ASSERT_TRUE(CanonicalLabels(shuffled.labels(), "labels", rule, from_shuffled.mutable_labels()).ok());
      EXPECT_EQ(twice.SerializeAsString(), once.SerializeAsString());
      EXPECT_EQ(from_shuffled.SerializeAsString(), once.SerializeAsString());
    }
  }
}

TEST(ConvertProperty, EnumsAndItemStatusesRoundTrip) {
  for (core::Action a : core::AllActions()) {
    auto back = ActionFromProto(ActionToProto(a), "action");
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, a);
  }
  for (core::Robot r : core::Robots()) {
    auto back = RobotFromProto(RobotToProto(r), "robot");
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, r);
  }
  for (const auto& spec : core::Categories()) {
    auto back = CategoryFromProto(CategoryToProto(spec.category), "category");
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, spec.category);
  }
  std::mt19937_64 rng(PropertySeed() + 3);
  for (int c = 0; c < kCases; ++c) {
    // Every code the project uses, with random (also non-ASCII) text.
    const int code = 1 + static_cast<int>(rng() % 15);
    std::string message(rng() % 40, ' ');
    for (char& ch : message) ch = static_cast<char>('a' + rng() % 26);
    if (rng() % 4 == 0) message += "\xc3\xa9";
    const Status status(static_cast<StatusCode>(code), message);
    grace::v1::ItemError error;
    StatusToProto(status, &error);
    const Status back = StatusFromProto(ThroughTheWire(error));
    EXPECT_EQ(back.code(), status.code()) << code;
    EXPECT_EQ(back.message(), status.message());
  }
}

}  // namespace
}  // namespace grace::api
