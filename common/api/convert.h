// Conversions between the grace.v1 API messages and the core types. Every
// service adapter and client uses these, so a scene or label means the same
// thing everywhere and bad input is rejected with the same messages.
#pragma once

#include <optional>
#include <span>
#include <string_view>

#include <google/protobuf/repeated_field.h>

#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/core/status.h"
#include "grace/v1/types.pb.h"

namespace grace::api {

// Scene from the API: `features` (29, column order) or `features_by_name`
// (all 29, by column name or snake_case key), not both; the robot enum must
// be known. Then core::ValidateScene. Errors are INVALID_ARGUMENT naming
// `field` ("scenes[3]") and the feature.
StatusOr<core::Scene> SceneFromProto(const grace::v1::Scene& proto, std::string_view field);
// The same without the raw-range check (core::ValidateScene), for callers
// that serve min-max normalised features (data_test.csv).
StatusOr<core::Scene> SceneFromProtoUnvalidated(const grace::v1::Scene& proto, std::string_view field);
// Writes `features` (column order), never features_by_name.
void SceneToProto(const core::Scene& scene, grace::v1::Scene* proto);

grace::v1::Robot RobotToProto(core::Robot robot);
StatusOr<core::Robot> RobotFromProto(int robot, std::string_view field);

grace::v1::Action ActionToProto(core::Action action);
// ACTION_UNSPECIFIED and unknown numbers are INVALID_ARGUMENT naming field.
StatusOr<core::Action> ActionFromProto(int action, std::string_view field);

grace::v1::ExplanationCategory CategoryToProto(core::Category category);
StatusOr<core::Category> CategoryFromProto(int category, std::string_view field);

// Pole of an encoded value: POSITIVE above 0.5, NEGATIVE below, NEUTRAL at
// exactly 0.5.
grace::v1::Pole PoleOf(double encoded);

// Labels from the API. Categories not listed are 0.5 (not mentioned). A label
// that gives only a pole (value left 0) takes the pole's value; a value whose
// sign disagrees with a given pole, a duplicate category or an unspecified
// category is INVALID_ARGUMENT naming field[i].
StatusOr<core::Labels> LabelsFromProto(
    const google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>& labels, std::string_view field);
// Seven labels in category order. probability[i] when given (a labeller's
// confidence), else max(v, 1 - v).
void LabelsToProto(const core::Labels& labels, std::optional<std::span<const double, core::kCategoryCount>> probability,
                   google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>* out);

// Where the probability of a label written by CanonicalLabels comes from.
enum class LabelProbability {
  kFromValue,  // max(v, 1 - v), whatever the input says
  kKeepGiven,  // the input's probability when above 0 (a labeller's confidence), else max(v, 1 - v)
};
// The seven labels in category order (as LabelsToProto writes them) from a
// list that may name fewer (read as LabelsFromProto reads it, same messages).
// The one conversion an explanation goes through in the orchestrator: the
// result is what the autoencoder gets and what the answer reports.
Status CanonicalLabels(const google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>& labels,
                       std::string_view field, LabelProbability probability,
                       google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel>* out);

// A failed item of a batch or stream answer: the Status's code and message.
void StatusToProto(const Status& status, grace::v1::ItemError* error);
// The item's status: OK when no error is set; an unknown code is UNKNOWN.
Status StatusFromProto(const grace::v1::ItemError& error);

}  // namespace grace::api
