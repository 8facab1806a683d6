#include "common/eval/gate_search.h"

#include <vector>

#include <gtest/gtest.h>

namespace grace::eval {
namespace {

using ml::GateFamily;
using ml::HyperParams;

// The bagged SVM row searches the SVM row's candidates with
// BaggingClassifier's defaults (10 members, max_samples 1.0).
TEST(GateSearchTest, BaggedSvmSharesTheSvmCandidates) {
  EXPECT_EQ(DefaultCandidateCount(GateFamily::kSvmBagging), DefaultCandidateCount(GateFamily::kSvm));
  const std::vector<HyperParams> svm = SampleCandidates(GateFamily::kSvm, 8, 3);
  const std::vector<HyperParams> bagged = SampleCandidates(GateFamily::kSvmBagging, 8, 3);
  ASSERT_EQ(svm.size(), bagged.size());
  for (size_t i = 0; i < svm.size(); ++i) {
    EXPECT_EQ(bagged[i]["C"], svm[i]["C"]) << i;
    EXPECT_EQ(bagged[i]["gamma"], svm[i]["gamma"]) << i;
    EXPECT_EQ(bagged[i]["n_estimators"], 10) << i;
    EXPECT_EQ(bagged[i]["max_samples"], 1.0) << i;
  }
  EXPECT_NE(SampleCandidates(GateFamily::kSvm, 8, 4)[0]["C"], svm[0]["C"]);
}

}  // namespace
}  // namespace grace::eval
