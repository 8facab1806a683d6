// grace-autoencoder: the GRACE autoencoder behind gRPC (grace.v1.AutoencoderService).
// Correct(S_LLM, E_human) -> S', E' (condition c0); Explain(S_human) -> the
// seven categories most likely first, plus S' (condition c1). Both take
// batches. The model is reloadable (SIGHUP) without failing a call.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <google/protobuf/repeated_field.h>

#include "common/core/schema.h"
#include "common/core/status.h"
#include "common/ml/nn/grace_model.h"
#include "common/rpc/metrics.h"
#include "common/rpc/limits.h"
#include "common/rpc/reloadable.h"
#include "grace/v1/autoencoder.grpc.pb.h"

namespace grace::services::autoencoder {

// The domain work of one call, without gRPC (validation of every item first,
// then one batched forward pass).
Status CorrectBatch(const ml::GraceModel& model, const grace::v1::CorrectRequest& request,
                    grace::v1::CorrectResponse* response);
Status ExplainBatch(const ml::GraceModel& model, const grace::v1::ExplainRequest& request,
                    grace::v1::ExplainResponse* response);
// Value-of-information questions (ml::Whatif) with their texts.
Status WhatifBatch(const ml::GraceModel& model, const grace::v1::WhatifRequest& request,
                   grace::v1::WhatifResponse* response);

class AutoencoderService final : public grace::v1::AutoencoderService::CallbackService {
 public:
  // metrics (may be null in tests) gets grace_model_info and
  // grace_model_reload_total.
  AutoencoderService(std::string model_path, rpc::Metrics* metrics);

  // First load and SIGHUP reload: the artifact at the --model path. A failed
  // reload keeps the current model.
  Status Load() { return model_.Load(); }
  // --max-batch-items and --max-inflight for Correct, Explain and Whatif.
  void SetLimits(rpc::CallLimits limits) { limits_ = limits; }
  std::shared_ptr<const rpc::Reloadable<ml::GraceModel>::Loaded> current() const { return model_.current(); }

  grpc::ServerUnaryReactor* Correct(grpc::CallbackServerContext* context, const grace::v1::CorrectRequest* request,
                                    grace::v1::CorrectResponse* response) override;
  grpc::ServerUnaryReactor* Explain(grpc::CallbackServerContext* context, const grace::v1::ExplainRequest* request,
                                    grace::v1::ExplainResponse* response) override;
  grpc::ServerUnaryReactor* Whatif(grpc::CallbackServerContext* context, const grace::v1::WhatifRequest* request,
                                   grace::v1::WhatifResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const grace::v1::GetModelInfoRequest* request,
                                         grace::v1::ModelInfo* response) override;

 private:
  rpc::Reloadable<ml::GraceModel> model_;
  rpc::CallLimits limits_;
};

}  // namespace grace::services::autoencoder
