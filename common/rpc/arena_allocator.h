// Server-side message allocation on a protobuf arena, for callback services:
// register with Service::SetMessageAllocatorFor_<Method>(&allocator). A call's
// request and response (and everything nested in them) come from one arena
// that is dropped when the call ends, instead of one malloc per message,
// string and repeated field.
#pragma once

#include <malloc.h>

#include <cstddef>

#include <google/protobuf/arena.h>
#include <grpcpp/support/message_allocator.h>

namespace grace::rpc {

template <typename Req, typename Resp>
class ArenaMessageAllocator final : public grpc::MessageAllocator<Req, Resp> {
 public:
  grpc::MessageHolder<Req, Resp>* AllocateMessages() override { return new Holder(); }

 private:
  class Holder final : public grpc::MessageHolder<Req, Resp> {
   public:
    Holder() {
      this->set_request(google::protobuf::Arena::CreateMessage<Req>(&arena_));
      this->set_response(google::protobuf::Arena::CreateMessage<Resp>(&arena_));
    }
    // After a call whose messages took more than this, the freed memory is
    // handed back to the system: glibc would otherwise keep it for reuse,
    // and the resident size would stay at the peak of the largest call.
    static constexpr size_t kTrimAfterBytes = size_t{8} << 20;
    void Release() override {
      const bool big = arena_.SpaceAllocated() > kTrimAfterBytes;
      delete this;
      if (big) malloc_trim(0);
    }

   private:
    google::protobuf::Arena arena_;
  };
};

}  // namespace grace::rpc
