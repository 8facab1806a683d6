#include "common/api/model_info.h"

#include <gtest/gtest.h>

namespace grace::api {
namespace {

TEST(MetadataDetails, StringsAsTheyAreOthersAsJson) {
  const auto metadata = nlohmann::json::parse(R"({"family":"svm","c":0.5,"features":[1,2],"ok":true})");
  const ModelDetails details = MetadataDetails(metadata);
  EXPECT_EQ(details.at("family"), "svm");
  EXPECT_EQ(details.at("c"), "0.5");
  EXPECT_EQ(details.at("features"), "[1,2]");
  EXPECT_EQ(details.at("ok"), "true");
  EXPECT_TRUE(MetadataDetails(nlohmann::json::array({1, 2})).empty());
  EXPECT_TRUE(MetadataDetails(nlohmann::json()).empty());
}

TEST(FillModelInfo, FillsEveryFieldAndReplacesDetails) {
  grace::v1::ModelInfo info;
  (*info.mutable_details())["stale"] = "x";
  FillModelInfo("gate", "gate-svm-1", 1234, {{"family", "svm"}, {"threshold", "0.5"}}, &info);
  EXPECT_EQ(info.service(), "gate");
  EXPECT_EQ(info.model_id(), "gate-svm-1");
  EXPECT_EQ(info.build_version(), GRACE_VERSION);
  EXPECT_EQ(info.loaded_at_unix_ms(), 1234);
  ASSERT_EQ(info.details().size(), 2u);
  EXPECT_EQ(info.details().at("threshold"), "0.5");
}

TEST(FillModelInfo, RedactsSecretsAndPaths) {
  grace::v1::ModelInfo info;
  FillModelInfo("llm", "m", 1,
                {{"base_url", "https://key:secret@llm.example.com/v1?api-key=k"},
                 {"cache_l2", "sqlite:/srv/private/llm.db"}},
                &info);
  EXPECT_EQ(info.details().at("base_url"), "https://***@llm.example.com/v1?***");
  EXPECT_EQ(info.details().at("cache_l2"), "sqlite:llm.db");
}

}  // namespace
}  // namespace grace::api
