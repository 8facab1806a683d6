#include "common/api/convert.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace grace::api {
namespace {

std::string Str(std::string_view s) { return std::string(s); }

}  // namespace

StatusOr<core::Scene> SceneFromProtoUnvalidated(const grace::v1::Scene& proto, std::string_view field) {
  const std::string f(field);
  GRACE_ASSIGN_OR_RETURN(const core::Robot robot, RobotFromProto(proto.robot(), f + ".robot"));
  const bool by_list = proto.features_size() > 0;
  const bool by_name = proto.features_by_name_size() > 0;
  if (by_list && by_name) {
    return InvalidArgument(f + ": give either features or features_by_name, not both");
  }
  if (!by_list && !by_name) {
    return InvalidArgument(f + ".features is empty, expected " + std::to_string(core::kSceneFeatureCount) +
                           " values (or features_by_name)");
  }
  if (by_list) {
    return core::SceneFromFeatures(proto.scene_id(), robot,
                                   std::span<const double>(proto.features().data(), proto.features_size()),
                                   f + ".features");
  }
  core::Scene scene;
  scene.id = proto.scene_id();
  scene.robot = robot;
  std::array<bool, core::kSceneFeatureCount> seen{};
  // Sorted so that the first bad name reported does not depend on map order.
  std::vector<std::pair<std::string, double>> entries(proto.features_by_name().begin(),
                                                      proto.features_by_name().end());
  std::sort(entries.begin(), entries.end());
  for (const auto& [name, value] : entries) {
    auto index = core::FeatureIndex(name);
    if (!index) return InvalidArgument(f + ".features_by_name: unknown feature '" + name + "'");
    if (seen[*index]) {
      return InvalidArgument(f + ".features_by_name: feature '" + Str(core::SceneFeatures()[*index].key) +
                             "' given twice (as column name and key)");
    }
    seen[*index] = true;
    scene.features[*index] = value;
  }
  for (int i = 0; i < core::kSceneFeatureCount; ++i) {
    if (!seen[i]) {
      return InvalidArgument(f + ".features_by_name is missing '" + Str(core::SceneFeatures()[i].key) + "' (" +
                             Str(core::SceneFeatures()[i].column) + ")");
    }
  }
  return scene;
}

StatusOr<core::Scene> SceneFromProto(const grace::v1::Scene& proto, std::string_view field) {
  GRACE_ASSIGN_OR_RETURN(core::Scene scene, SceneFromProtoUnvalidated(proto, field));
  GRACE_RETURN_IF_ERROR(core::ValidateScene(scene, field));
  return scene;
}

void SceneToProto(const core::Scene& scene, grace::v1::Scene* proto) {
  proto->set_scene_id(scene.id);
  proto->set_robot(RobotToProto(scene.robot));
  proto->clear_features();
  proto->clear_features_by_name();
  for (double v : scene.features) proto->add_features(v);
}

grace::v1::Robot RobotToProto(core::Robot robot) { return static_cast<grace::v1::Robot>(static_cast<int>(robot)); }

StatusOr<core::Robot> RobotFromProto(int robot, std::string_view field) {
  if (robot < 0 || robot > core::kRobotCount) {
    return InvalidArgument(Str(field) + " is " + std::to_string(robot) + ", not a known robot");
  }
  return static_cast<core::Robot>(robot);
}

grace::v1::Action ActionToProto(core::Action action) {
  return static_cast<grace::v1::Action>(static_cast<int>(action));
}

StatusOr<core::Action> ActionFromProto(int action, std::string_view field) {
  if (action == 0) return InvalidArgument(Str(field) + " is ACTION_UNSPECIFIED, expected an action");
  if (action < 0 || action > core::kActionCount) {
    return InvalidArgument(Str(field) + " is " + std::to_string(action) + ", not a known action");
  }
  return static_cast<core::Action>(action);
}

grace::v1::ExplanationCategory CategoryToProto(core::Category category) {
  return static_cast<grace::v1::ExplanationCategory>(static_cast<int>(category) + 1);
}

StatusOr<core::Category> CategoryFromProto(int category, std::string_view field) {
  if (category == 0) return InvalidArgument(Str(field) + " is EXPLANATION_CATEGORY_UNSPECIFIED");
  if (category < 0 || category > core::kCategoryCount) {
    return InvalidArgument(Str(field) + " is " + std::to_string(category) + ", not a known explanation category");
  }
  return static_cast<core::Category>(category - 1);
}

grace::v1::Pole PoleOf(double encoded) {
  if (encoded > core::kNeutralLabel) return grace::v1::POLE_POSITIVE;
  if (encoded < core::kNeutralLabel) return grace::v1::POLE_NEGATIVE;
  return grace::v1::POLE_NEUTRAL;
}

StatusOr<core::Labels> LabelsFromProto(
    const google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>& labels, std::string_view field) {
  core::Labels out = core::NeutralLabels();
  std::array<bool, core::kCategoryCount> seen{};
  for (int i = 0; i < labels.size(); ++i) {
    const auto& label = labels[i];
    const std::string where = Str(field) + "[" + std::to_string(i) + "]";
    GRACE_ASSIGN_OR_RETURN(const core::Category category, CategoryFromProto(label.category(), where + ".category"));
    const int c = static_cast<int>(category);
    if (seen[c]) {
      return InvalidArgument(where + ": category " + Str(core::Categories()[c].key) + " given twice");
    }
    seen[c] = true;
    double value = label.value();
    const grace::v1::Pole pole = label.pole();
    if (pole != grace::v1::POLE_UNSPECIFIED && value == 0.0) {
      // Only the pole was given; proto3 cannot tell "0" from "unset".
      value = pole == grace::v1::POLE_POSITIVE ? 1.0 : pole == grace::v1::POLE_NEUTRAL ? 0.5 : 0.0;
    }
    if (!std::isfinite(value) || value < 0.0 || value > 1.0) {
      return InvalidArgument(where + ".value (" + Str(core::Categories()[c].key) + ") is " + std::to_string(value) +
                             ", expected a value in [0, 1]");
    }
    if (pole != grace::v1::POLE_UNSPECIFIED && pole != PoleOf(value)) {
      return InvalidArgument(where + ": value " + std::to_string(value) + " does not point to pole " +
                             grace::v1::Pole_Name(pole) + " (" + Str(core::Categories()[c].key) + ")");
    }
    out[c] = value;
  }
  return out;
}

void LabelsToProto(const core::Labels& labels, std::optional<std::span<const double, core::kCategoryCount>> probability,
                   google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>* out) {
  out->Clear();
  for (int c = 0; c < core::kCategoryCount; ++c) {
    auto* label = out->Add();
    label->set_category(CategoryToProto(static_cast<core::Category>(c)));
    label->set_value(labels[c]);
    label->set_pole(PoleOf(labels[c]));
    label->set_probability(probability ? (*probability)[c] : std::max(labels[c], 1.0 - labels[c]));
  }
}

Status CanonicalLabels(const google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>& labels,
                       std::string_view field, LabelProbability probability,
                       google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>* out) {
  GRACE_ASSIGN_OR_RETURN(const core::Labels values, LabelsFromProto(labels, field));
  if (probability == LabelProbability::kFromValue) {
    LabelsToProto(values, std::nullopt, out);
    return Status::Ok();
  }
  std::array<double, core::kCategoryCount> given;
  for (int c = 0; c < core::kCategoryCount; ++c) given[c] = std::max(values[c], 1.0 - values[c]);
  // LabelsFromProto has checked that every category is known and given once.
  for (const auto& label : labels) {
    if (label.probability() > 0) given[label.category() - 1] = label.probability();
  }
  LabelsToProto(values, std::span<const double, core::kCategoryCount>(given), out);
  return Status::Ok();
}

void StatusToProto(const Status& status, grace::v1::ItemError* error) {
  error->set_code(static_cast<int>(status.code()));
  error->set_message(status.message());
}

Status StatusFromProto(const grace::v1::ItemError& error) {
  if (error.code() == 0) return Status::Ok();
  const bool known = error.code() > 0 && error.code() <= static_cast<int>(StatusCode::kDataLoss);
  return Status(known ? static_cast<StatusCode>(error.code()) : StatusCode::kUnknown, error.message());
}

}  // namespace grace::api
