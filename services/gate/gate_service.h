// grace-gate: the uncertainty gate behind gRPC (grace.v1.GateService).
// Classify(scenes) -> p_uncertain and label per scene; the model is
// reloadable (SIGHUP) without failing a call.
//
// Robots: a MANNERS-DB+ gate needs each scene's robot (it is part of the
// model input) and rejects ROBOT_UNSPECIFIED; a MANNERS-DB gate has no robot
// input and ignores the robot, so one robot client can talk to either kind.
#pragma once

#include <memory>
#include <string>

#include "common/core/status.h"
#include "common/ml/gate/gate_artifact.h"
#include "common/rpc/arena_allocator.h"
#include "common/rpc/limits.h"
#include "common/rpc/metrics.h"
#include "common/rpc/reloadable.h"
#include "grace/v1/gate.grpc.pb.h"

namespace grace::services::gate {

// Validates every scene (INVALID_ARGUMENT naming scenes[i] and the field),
// then one batched prediction.
Status ClassifyScenes(const ml::GatePredictor& model, const grace::v1::ClassifyRequest& request,
                      grace::v1::ClassifyResponse* response);

class GateService final : public grace::v1::GateService::CallbackService {
 public:
  // metrics (may be null in tests) gets grace_model_info and
  // grace_model_reload_total.
  GateService(std::string model_path, rpc::Metrics* metrics);

  // First load and SIGHUP reload of the --model path; a failed reload keeps
  // the current model.
  Status Load() { return model_.Load(); }
  // --max-batch-items and --max-inflight for Classify.
  void SetLimits(rpc::CallLimits limits) { limits_ = limits; }
  std::shared_ptr<const rpc::Reloadable<ml::GatePredictor>::Loaded> current() const { return model_.current(); }

  grpc::ServerUnaryReactor* Classify(grpc::CallbackServerContext* context, const grace::v1::ClassifyRequest* request,
                                     grace::v1::ClassifyResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const grace::v1::GetModelInfoRequest* request,
                                         grace::v1::ModelInfo* response) override;

 private:
  rpc::Reloadable<ml::GatePredictor> model_;
  rpc::CallLimits limits_;
  rpc::ArenaMessageAllocator<grace::v1::ClassifyRequest, grace::v1::ClassifyResponse> classify_messages_;
};

}  // namespace grace::services::gate
