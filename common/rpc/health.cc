#include "common/rpc/health.h"

#include <condition_variable>
#include <mutex>
#include <thread>

#include <grpcpp/generic/generic_stub.h>

#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/tsan_handover.h"

namespace grace::rpc {
namespace {

// grpc++ ships the health server but no client stub, so the two tiny
// messages are encoded by hand: HealthCheckRequest{string service = 1} and
// HealthCheckResponse{ServingStatus status = 1}.
std::string EncodeRequest(const std::string& service) {
  std::string out;
  if (service.empty()) return out;
  out.push_back(0x0a);
  out.push_back(static_cast<char>(service.size()));  // services names are short (< 128)
  out += service;
  return out;
}

HealthState DecodeResponse(const std::string& bytes) {
  if (bytes.size() >= 2 && bytes[0] == 0x08) {
    switch (bytes[1]) {
      case 1: return HealthState::kServing;
      case 2: return HealthState::kNotServing;
      case 3: return HealthState::kServiceUnknown;
      default: break;
    }
  }
  return HealthState::kUnknown;  // status 0 is encoded as an empty message
}

}  // namespace

StatusOr<HealthState> CheckHealth(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                                  std::chrono::milliseconds timeout) {
  grpc::GenericStub stub(channel);
  const std::string req = EncodeRequest(service);
  grpc::Slice slice(req);
  grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status status;
  // gRPC runs the callback once the call has completed: what this thread
  // set up (the context, the request) is the callback's.
  tsan::HandOver(&ctx, tsan::Edge::kStart);
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) {
                   tsan::TakeOver(&ctx, tsan::Edge::kStart);
                   std::lock_guard<std::mutex> lock(mu);
                   status = std::move(s);
                   done = true;
                   cv.notify_one();
                 });
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done; });
  if (!status.ok()) return FromGrpc(status, "health check");
  std::vector<grpc::Slice> slices;
  (void)response.Dump(&slices);
  std::string bytes;
  for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return DecodeResponse(bytes);
}

Status WaitUntilServing(const std::string& target, std::chrono::milliseconds timeout,
                        const ChannelSecurityOptions& security) {
  GRACE_ASSIGN_OR_RETURN(const std::string resolved, ResolveTarget(target));
  GRACE_ASSIGN_OR_RETURN(const auto credentials, MakeChannelCredentials(security));
  grpc::ChannelArguments args;
  AddChannelSecurityArgs(security, &args);
  auto channel = grpc::CreateCustomChannel(resolved, credentials, args);
  const auto end = std::chrono::steady_clock::now() + timeout;
  Status last = Unavailable(target + " did not answer");
  while (std::chrono::steady_clock::now() < end) {
    auto st = CheckHealth(channel, "", std::chrono::milliseconds(500));
    if (st.ok() && *st == HealthState::kServing) return Status::Ok();
    last = st.ok() ? Unavailable(target + " is NOT_SERVING") : st.status();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return Status(last.code(), "waiting for " + target + " to be SERVING: " + last.message());
}

}  // namespace grace::rpc
