// What GetModelInfo may show: secrets in URLs and host paths are taken out,
// what tells deployments apart stays.
#include "common/security/redaction.h"

#include <gtest/gtest.h>

namespace grace::security {
namespace {

TEST(RedactUrl, DropsUserInfoAndQueryKeepsHostPortAndPath) {
  EXPECT_EQ(RedactUrl("https://user:pw@llm.example.com:8443/v1/chat?api-key=abc&x=1#frag"),
            "https://***@llm.example.com:8443/v1/chat?***");
  EXPECT_EQ(RedactUrl("redis://:s3cret@redis:6379/2"), "redis://***@redis:6379/2");
  EXPECT_EQ(RedactUrl("http://127.0.0.1:8000"), "http://127.0.0.1:8000");
  EXPECT_EQ(RedactUrl("http://h/p#only-fragment"), "http://h/p");
  EXPECT_EQ(RedactUrl("http://h?k=v"), "http://h?***");
  // An '@' in the path is not user info.
  EXPECT_EQ(RedactUrl("https://h/a@b"), "https://h/a@b");
  EXPECT_EQ(RedactUrl("not a url"), "not a url");
}

TEST(RedactValue, FilePathsKeepTheirNameOnly) {
  EXPECT_EQ(RedactValue("/var/lib/grace/models/gate.model"), "gate.model");
  EXPECT_EQ(RedactValue("./build/demo/twin/"), "twin");
  EXPECT_EQ(RedactValue("sqlite:/var/cache/grace/llm-cache.db"), "sqlite:llm-cache.db");
  EXPECT_EQ(RedactValue("https://k:v@h/v1"), "https://***@h/v1");
  // Plain values an operator needs pass unchanged.
  for (const char* keep : {"svm", "0.5", "zhang-flan-t5@1", "none", "127.0.0.1:7101", "dns:///grace-gate:7101",
                           "redis:6379"}) {
    EXPECT_EQ(RedactValue(keep), keep);
  }
}

TEST(RedactDetails, EveryValue) {
  std::map<std::string, std::string> details{{"base_url", "http://u:p@10.0.0.2:8000/v1?token=t"},
                                             {"data", "/home/me/secret-project/mannersdb"},
                                             {"family", "svm"}};
  RedactDetails(details);
  EXPECT_EQ(details.at("base_url"), "http://***@10.0.0.2:8000/v1?***");
  EXPECT_EQ(details.at("data"), "mannersdb");
  EXPECT_EQ(details.at("family"), "svm");
}

}  // namespace
}  // namespace grace::security
