// ThreadSanitizer annotations for the orderings gRPC promises but TSan
// cannot see. Debian's libgrpc, libgrpc++ and Abseil are not built with TSan,
// so when the project hands an object to gRPC on one thread and gRPC calls
// back on another, the ordering between the two (Abseil mutexes and atomics
// inside uninstrumented code) is invisible and every such hand-over reads as
// a data race. Suppressing those reports by frame would also hide real races
// inside handlers and callbacks; instead the project tells TSan about each
// ordering the gRPC API guarantees, and only those: HandOver(object, edge)
// right before the project gives the object to gRPC, TakeOver(object, edge)
// at the entry of the callback that gRPC promises runs after it. Anything
// that gRPC does not order (two calls' handlers, a reaction and a backend
// callback, a write and an unrelated read) stays unordered for TSan, so a
// race there is still reported (tests/sanitizer/canary_handler_race.cc).
//
// Outside the TSan build (CMake -DGRACE_TSAN=ON defines GRACE_TSAN; the
// build undefines __SANITIZE_THREAD__, see CMakeLists.txt) these compile to
// nothing.
#pragma once

#ifdef GRACE_TSAN
#include <sanitizer/tsan_interface.h>
#endif

namespace grace::rpc::tsan {

// The kind of ordering. Each object has one TSan synchronisation address per
// edge (its address plus the edge's number), so that a callback takes only
// what gRPC orders before that callback, not everything anyone handed over
// on the same object.
enum class Edge : unsigned char {
  // Server start (BuildAndStart) -> every handler of a registered service;
  // a handler's return of its reactor -> every reaction of that reactor;
  // a client call's start -> its completion callback.
  kStart = 0,
  kRead = 1,   // StartRead -> the OnReadDone of that read
  kWrite = 2,  // StartWrite -> the OnWriteDone of that write
  kDone = 3,   // Finish, and the end of every reaction -> OnDone
};
inline constexpr int kEdgeCount = 4;

namespace internal {
template <typename T>
void* Address(const T* object, Edge edge) {
  // Distinct addresses per edge stay inside the object.
  static_assert(sizeof(T) >= kEdgeCount, "a hand-over object needs one byte per edge");
  return const_cast<char*>(reinterpret_cast<const char*>(object)) + static_cast<int>(edge);
}
}  // namespace internal

// Everything this thread did so far happens-before a later TakeOver of the
// same object and edge (TSan: release).
template <typename T>
inline void HandOver(const T* object, Edge edge) {
#ifdef GRACE_TSAN
  __tsan_release(internal::Address(object, edge));
#else
  (void)object;
  (void)edge;
#endif
}

// This thread now sees what every HandOver of this object and edge did
// before it (TSan: acquire).
template <typename T>
inline void TakeOver(const T* object, Edge edge) {
#ifdef GRACE_TSAN
  __tsan_acquire(internal::Address(object, edge));
#else
  (void)object;
  (void)edge;
#endif
}

// A server reactor's reaction (OnReadDone, OnWriteDone, OnCancel): at entry
// it takes the handler's return (kStart) and, for a read or a write, the
// operation's start; at exit it hands what it did to OnDone. gRPC runs a
// reactor's reactions only after the handler returned it, runs OnReadDone /
// OnWriteDone after the StartRead / StartWrite they complete, and runs
// OnDone after every other reaction has returned (grpcpp/support/
// server_callback.h: "all operations associated with this RPC have
// completed"), so the reactor is alive until the reaction returns.
template <typename T>
class Reaction {
 public:
  Reaction(const T* reactor, Edge edge) : reactor_(reactor) {
    TakeOver(reactor_, Edge::kStart);
    if (edge != Edge::kStart) TakeOver(reactor_, edge);
  }
  ~Reaction() { HandOver(reactor_, Edge::kDone); }
  Reaction(const Reaction&) = delete;
  Reaction& operator=(const Reaction&) = delete;

 private:
  const T* reactor_;
};

// At OnDone's entry: the handler's return, every Finish and every reaction
// happen before it (gRPC calls OnDone last, once all of them are done).
template <typename T>
inline void TakeOverAtDone(const T* reactor) {
  TakeOver(reactor, Edge::kStart);
  TakeOver(reactor, Edge::kDone);
}

}  // namespace grace::rpc::tsan
