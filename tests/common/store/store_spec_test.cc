// The one spelling of a persistent tier shared by --cache-l2 and --memory.
#include <gtest/gtest.h>

#include "common/store/store_spec.h"

namespace grace::store {
namespace {

TEST(StoreSpec, Parses) {
  EXPECT_EQ(ParseStoreSpec("", "--x")->kind, StoreSpec::Kind::kNone);
  EXPECT_EQ(ParseStoreSpec("none", "--x")->kind, StoreSpec::Kind::kNone);
  auto s = ParseStoreSpec("sqlite:/tmp/a.sqlite", "--x");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->kind, StoreSpec::Kind::kSqlite);
  EXPECT_EQ(s->path, "/tmp/a.sqlite");
  auto r = ParseStoreSpec("redis://cache.local:6380/2", "--x");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->kind, StoreSpec::Kind::kRedis);
  EXPECT_EQ(r->host, "cache.local");
  EXPECT_EQ(r->port, 6380);
  EXPECT_EQ(r->db, 2);
  EXPECT_EQ(ParseStoreSpec("redis://h", "--x")->port, 6379);
}

TEST(StoreSpec, ErrorsNameTheFlagAndValue) {
  for (const char* bad : {"sqlite:", "redis://", "redis://h:port", "redis://h/db", "memcached://h"}) {
    auto s = ParseStoreSpec(bad, "--memory");
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.status().message().find("--memory"), std::string::npos) << s.status().message();
  }
}

}  // namespace
}  // namespace grace::store
