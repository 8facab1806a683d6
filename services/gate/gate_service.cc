#include "services/gate/gate_service.h"

#include <string>
#include <string_view>
#include <vector>

#include "common/api/convert.h"
#include "common/api/model_info.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/handover_reactor.h"
#include "common/rpc/model_call.h"

namespace grace::services::gate {
namespace {

constexpr std::string_view kService = "gate";

}  // namespace

Status ClassifyScenes(const ml::GatePredictor& model, const grace::v1::ClassifyRequest& request,
                      grace::v1::ClassifyResponse* response) {
  const int n = request.scenes_size();
  const bool needs_robot = model.kind() == core::DatasetKind::kMannersDbPlus;
  std::vector<core::Scene> scenes;
  scenes.reserve(n);
  for (int i = 0; i < n; ++i) {
    const std::string field = "scenes[" + std::to_string(i) + "]";
    GRACE_ASSIGN_OR_RETURN(core::Scene scene, api::SceneFromProto(request.scenes(i), field));
    if (needs_robot && scene.robot == core::Robot::kUnspecified) {
      return InvalidArgument(field + ".robot is ROBOT_UNSPECIFIED; this gate model (" + model.model_id() +
                             ", MANNERS-DB+) needs the acting robot (ROBOT_PEPPER, ROBOT_NAO or ROBOT_PR2)");
    }
    scenes.push_back(std::move(scene));
  }
  response->set_model_id(model.model_id());
  if (n == 0) return Status::Ok();
  // The encoding training used (core::ModelFeatures): a MANNERS-DB gate
  // reads the 29 features and ignores the robot.
  const Eigen::MatrixXd x = ml::ModelFeatureMatrix(scenes, model.kind());
  GRACE_ASSIGN_OR_RETURN(ml::GatePredictor::Answer answer, model.CheckedClassify(x));
  const std::vector<double>& p = answer.p_uncertain;
  if (static_cast<int>(p.size()) != n) {
    return Internal("gate model returned " + std::to_string(p.size()) + " probabilities for " + std::to_string(n) +
                    " scenes");
  }
  const Eigen::MatrixXd scaled = request.return_scaled_features() ? model.ScaleFeatures(x) : Eigen::MatrixXd();
  response->mutable_results()->Reserve(n);
  for (int i = 0; i < n; ++i) {
    // NaN compares false with the threshold and would read as CERTAIN: a
    // model that cannot give a probability fails the call instead.
    if (!(p[i] >= 0.0 && p[i] <= 1.0)) {
      return Internal("gate model " + model.model_id() + " gave p_uncertain " + std::to_string(p[i]) + " for scenes[" +
                      std::to_string(i) + "] (not a probability)");
    }
    auto* result = response->add_results();
    result->set_scene_id(request.scenes(i).scene_id());
    result->set_p_uncertain(p[i]);
    // The label is the paper's rule on the raw probability (calibration does
    // not move it); p_uncertain is the calibrated probability.
    result->set_label(answer.uncertain[i] ? grace::v1::CERTAINTY_UNCERTAIN : grace::v1::CERTAINTY_CERTAIN);
    if (scaled.rows() == n) {
      result->mutable_scaled_features()->Reserve(static_cast<int>(scaled.cols()));
      for (Eigen::Index c = 0; c < scaled.cols(); ++c) result->add_scaled_features(scaled(i, c));
    }
  }
  return Status::Ok();
}

GateService::GateService(std::string model_path, rpc::Metrics* metrics)
    : model_(std::move(model_path), &ml::GatePredictor::Load,
             [](const ml::GatePredictor& m) { return m.model_id(); }, metrics) {
  SetMessageAllocatorFor_Classify(&classify_messages_);
}

grpc::ServerUnaryReactor* GateService::Classify(grpc::CallbackServerContext* context,
                                                const grace::v1::ClassifyRequest* request,
                                                grace::v1::ClassifyResponse* response) {
  // Every handler takes what the thread that started the server built, and
  // hands what it did to the one that shuts it down (TSan, handover_reactor.h).
  const rpc::HandlerScope handler(this);
  return rpc::ServeModelCall(context, model_, limits_, request->scenes_size(), "scenes", kService,
                             [&](const ml::GatePredictor& m) { return ClassifyScenes(m, *request, response); });
}

grpc::ServerUnaryReactor* GateService::GetModelInfo(grpc::CallbackServerContext* context,
                                                    const grace::v1::GetModelInfoRequest*,
                                                    grace::v1::ModelInfo* response) {
  const rpc::HandlerScope handler(this);
  auto* reactor = context->DefaultReactor();
  const auto loaded = model_.current();
  if (!loaded) {
    reactor->Finish(rpc::ModelNotLoaded(kService));
    return reactor;
  }
  const ml::GatePredictor& model = *loaded->model;
  api::ModelDetails details = api::MetadataDetails(model.metadata());
  details["family"] = model.family();
  details["threshold"] = std::to_string(model.threshold());
  details["dataset_kind"] = std::string(core::DatasetKindName(model.kind()));
  api::FillModelInfo("gate", model.model_id(), loaded->loaded_at_unix_ms, details, response);
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

}  // namespace grace::services::gate
