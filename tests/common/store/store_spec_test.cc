// The one spelling of a persistent tier shared by --cache-l2 and --memory.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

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

TEST(StoreSpec, RedisPasswordIsParsedAndNeverShown) {
  auto r = ParseStoreSpec("redis://:s3cret@cache.local:6380/1", "--memory");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->password, "s3cret");
  EXPECT_EQ(r->host, "cache.local");
  EXPECT_EQ(r->port, 6380);
  EXPECT_EQ(r->db, 1);
  EXPECT_EQ(ParseStoreSpec("redis://user:pw@h:1", "--x")->password, "pw");
  EXPECT_EQ(ParseStoreSpec("redis://h:1", "--x")->password, "");
  auto bad = ParseStoreSpec("redis://:s3cret@h:port", "--memory");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().find("s3cret"), std::string::npos) << bad.status().message();
  EXPECT_NE(bad.status().message().find("redis://***@h:port"), std::string::npos) << bad.status().message();
  EXPECT_EQ(RedactStoreSpec("redis://:pw@h:1/2"), "redis://***@h:1/2");
  EXPECT_EQ(RedactStoreSpec("sqlite:/a@b"), "sqlite:/a@b");
}

TEST(StoreSpec, PasswordFileFirstLineWithoutTrailingSpace) {
  const std::string path = ::testing::TempDir() + "/grace_store_password_test";
  { std::ofstream(path) << "p@ss word \r\nsecond line\n"; }
  auto pw = ReadPasswordFile(path, "--memory-password-file");
  ASSERT_TRUE(pw.ok());
  EXPECT_EQ(*pw, "p@ss word");
  std::remove(path.c_str());
  auto missing = ReadPasswordFile(path, "--memory-password-file");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(missing.status().message().find("--memory-password-file"), std::string::npos);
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
