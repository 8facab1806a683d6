#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"

#include <gtest/gtest.h>

namespace grace::rpc {
namespace {

TEST(ResolveTarget, AddressListBecomesIpv4Uri) {
  EXPECT_EQ(ResolveTarget("127.0.0.1:7001,127.0.0.1:7002").value(), "ipv4:127.0.0.1:7001,127.0.0.1:7002");
  EXPECT_EQ(ResolveTarget("localhost:7001, localhost:7002").value(), "ipv4:127.0.0.1:7001,127.0.0.1:7002");
}

TEST(ResolveTarget, HostNameAndUrisPassThroughDns) {
  EXPECT_EQ(ResolveTarget("gate.grace.svc:7001").value(), "dns:///gate.grace.svc:7001");
  EXPECT_EQ(ResolveTarget("dns:///gate:7001").value(), "dns:///gate:7001");
}

TEST(ResolveTarget, BadEntriesNamed) {
  auto r = ResolveTarget("127.0.0.1:7001,nonsense");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("'nonsense'"), std::string::npos) << r.status().message();
  EXPECT_FALSE(ResolveTarget("").ok());
  EXPECT_FALSE(ResolveTarget("127.0.0.1:http").ok());
  EXPECT_FALSE(ResolveTarget("a:1,b:2").ok());
}

TEST(StatusMapping, CodesAreEqual) {
  grpc::Status g = ToGrpc(InvalidArgument("scene.features has 28 values"));
  EXPECT_EQ(g.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(g.error_message(), "scene.features has 28 values");
  Status back = FromGrpc(grpc::Status(grpc::StatusCode::UNAVAILABLE, "down"), "gate");
  EXPECT_EQ(back.code(), StatusCode::kUnavailable);
  EXPECT_EQ(back.message(), "gate: down");
}

}  // namespace
}  // namespace grace::rpc
