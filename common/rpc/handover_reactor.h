// The gRPC side of tsan_handover.h: the points where a callback service
// hands an object to gRPC, so that each handler, reactor and client callback
// says the hand-over once, in the same words. Every function here mirrors
// one promise of gRPC's callback API (grpcpp/support/server_callback.h,
// grpcpp/impl/codegen/client_callback.h); outside the TSan build they cost
// nothing (the annotations are empty and the wrappers inline to the call).
#pragma once

#include <utility>

#include <grpcpp/grpcpp.h>
#include <grpcpp/impl/service_type.h>

#include "common/rpc/tsan_handover.h"

namespace grace::rpc {

// Before a server that serves `service` starts: what this thread did so far
// (building the service, its backends, its models) happens-before every
// handler of it, since gRPC calls no handler before BuildAndStart.
inline void HandOverToHandlers(const grpc::Service* service) { tsan::HandOver(service, tsan::Edge::kStart); }

// For a handler's whole body, `service` being the handler's own service
// object: at entry it takes what HandOverToHandlers handed over; at exit it
// hands what the handler did to the thread that shuts the server down
// (TakeOverAfterShutdown), since Server::Shutdown returns only once all RPC
// processing has finished (grpcpp/server_interface.h), and that thread then
// destroys what the handlers used.
class HandlerScope {
 public:
  explicit HandlerScope(const grpc::Service* service) : service_(service) {
    tsan::TakeOver(service_, tsan::Edge::kStart);
  }
  ~HandlerScope() { tsan::HandOver(service_, tsan::Edge::kDone); }
  HandlerScope(const HandlerScope&) = delete;
  HandlerScope& operator=(const HandlerScope&) = delete;

 private:
  const grpc::Service* service_;
};

// After Server::Shutdown (or the server's destructor) has returned.
inline void TakeOverAfterShutdown(const grpc::Service* service) { tsan::TakeOver(service, tsan::Edge::kDone); }

// A handler returning its reactor: gRPC starts the reactor's reactions
// (OnReadDone, OnWriteDone, OnCancel, OnDone) only once the handler has
// returned it, so what the handler did happens-before each of them
// (tsan::Reaction and tsan::TakeOverAtDone take it).
template <typename Reactor>
Reactor* HandOverReactor(Reactor* reactor) {
  tsan::HandOver(reactor, tsan::Edge::kStart);
  return reactor;
}

// A unary reactor whose Finish hands the reactor (and the response it
// wrote) to OnDone: gRPC runs OnDone after the Finish has completed. Finish
// hides the base's, so every Finish of a derived reactor goes through it.
class HandOverUnaryReactor : public grpc::ServerUnaryReactor {
 public:
  void Finish(grpc::Status status) {
    tsan::HandOver(this, tsan::Edge::kDone);
    grpc::ServerUnaryReactor::Finish(std::move(status));
  }
};

// A bidi reactor whose StartRead, StartWrite and Finish hand the reactor to
// the OnReadDone, OnWriteDone and OnDone that complete them. gRPC allows one
// read and one write outstanding at a time, so the read and the write edge
// each order one operation after the previous one.
template <typename Request, typename Response>
class HandOverBidiReactor : public grpc::ServerBidiReactor<Request, Response> {
  using Base = grpc::ServerBidiReactor<Request, Response>;

 public:
  void StartRead(Request* request) {
    tsan::HandOver(this, tsan::Edge::kRead);
    Base::StartRead(request);
  }
  void StartWrite(const Response* response) {
    tsan::HandOver(this, tsan::Edge::kWrite);
    Base::StartWrite(response);
  }
  void Finish(grpc::Status status) {
    tsan::HandOver(this, tsan::Edge::kDone);
    Base::Finish(std::move(status));
  }
};

}  // namespace grace::rpc
