#include "common/eval/gate_search.h"

#include <cmath>
#include <random>
#include <string>

namespace grace::eval {

using ml::GateFamily;
using ml::GateFamilyName;
using ml::HyperParams;

namespace {

class Sampler {
 public:
  explicit Sampler(uint64_t seed) : rng_(seed) {}
  double LogUniform(double lo, double hi) {
    std::uniform_real_distribution<double> u(std::log(lo), std::log(hi));
    return std::exp(u(rng_));
  }
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  int Integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }  // inclusive
  template <typename T>
  const T& Choice(const std::vector<T>& v) {
    return v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(rng_)];
  }

 private:
  std::mt19937_64 rng_;
};

// Families keep the same draws for the same seed even if other families
// change: each has its own stream. The bagged SVM is the SVM row's variant
// (as Ov rows are of theirs), so it shares the SVM's stream and draws the
// same C and gamma: the two rows differ only by the bagging.
uint64_t FamilySeed(GateFamily family, uint64_t seed) {
  const GateFamily stream = family == GateFamily::kSvmBagging ? GateFamily::kSvm : family;
  uint64_t h = 1469598103934665603ULL;
  for (char c : GateFamilyName(stream)) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
  return h ^ (seed * 0x9e3779b97f4a7c15ULL);
}

HyperParams Draw(GateFamily family, Sampler& s) {
  switch (family) {
    case GateFamily::kLr:
      return {{"C", s.LogUniform(1e-3, 1e2)}};
    case GateFamily::kSvm:
      return {{"C", s.LogUniform(1e-1, 1e2)}, {"gamma", s.LogUniform(3e-3, 1e-1)}};
    case GateFamily::kSvmBagging: {
      // The SVM's draws (same stream, same order), and BaggingClassifier's
      // defaults for what the paper does not mention.
      HyperParams p = Draw(GateFamily::kSvm, s);
      p["n_estimators"] = 10;
      p["max_samples"] = 1.0;
      return p;
    }
    case GateFamily::kRf:
      return {{"n_estimators", s.Integer(100, 300)},
              {"max_depth", s.Integer(3, 12)},
              {"colsample_bynode", s.Uniform(0.1, 0.6)},
              {"subsample", s.Uniform(0.5, 0.9)},
              {"min_child_weight", s.LogUniform(0.5, 10.0)}};
    case GateFamily::kGb:
      return {{"n_estimators", s.Integer(50, 300)},
              {"learning_rate", s.LogUniform(0.01, 0.3)},
              {"max_depth", s.Integer(2, 6)},
              {"subsample", s.Uniform(0.5, 1.0)},
              {"colsample_bytree", s.Uniform(0.5, 1.0)},
              {"min_child_weight", s.LogUniform(0.5, 10.0)}};
    case GateFamily::kKnn: {
      static const std::vector<std::string> kWeights = {"uniform", "distance"};
      static const std::vector<int> kP = {1, 2};
      return {{"n_neighbors", s.Integer(1, 50)}, {"weights", s.Choice(kWeights)}, {"p", s.Choice(kP)}};
    }
    case GateFamily::kMlp: {
      static const std::vector<std::vector<int>> kHidden = {{32}, {64}, {100}, {64, 32}};
      return {{"hidden_layer_sizes", s.Choice(kHidden)},
              {"alpha", s.LogUniform(1e-5, 1e-1)},
              {"learning_rate_init", s.LogUniform(1e-4, 1e-2)}};
    }
  }
  return HyperParams::object();
}

}  // namespace

int DefaultCandidateCount(GateFamily family) {
  switch (family) {
    case GateFamily::kLr:
    case GateFamily::kSvm:
    case GateFamily::kSvmBagging:  // the SVM's candidates
    case GateFamily::kKnn:
      return 30;
    case GateFamily::kRf:
    case GateFamily::kGb:
      return 12;
    case GateFamily::kMlp:
      return 10;
  }
  return 10;
}

std::vector<HyperParams> SampleCandidates(GateFamily family, int count, uint64_t seed) {
  Sampler s(FamilySeed(family, seed));
  std::vector<HyperParams> out;
  out.reserve(count);
  for (int i = 0; i < count; ++i) out.push_back(Draw(family, s));
  return out;
}

nlohmann::json SearchSpaceDescription(GateFamily family) {
  switch (family) {
    case GateFamily::kLr:
      return {{"C", "loguniform(1e-3, 1e2)"}};
    case GateFamily::kSvm:
      return {{"C", "loguniform(0.1, 100)"},
              {"gamma", "loguniform(0.003, 0.1), around scikit-learn's gamma='scale' = 1/29 for 29 standardised features"}};
    case GateFamily::kSvmBagging:
      return {{"C", "loguniform(0.1, 100), the same draws as svm"},
              {"gamma", "loguniform(0.003, 0.1), the same draws as svm"},
              {"n_estimators", "10 (fixed, BaggingClassifier default)"},
              {"max_samples", "1.0 (fixed, BaggingClassifier default: n rows drawn with replacement)"},
              {"aggregation", "vote (fixed: SVC(probability=False) members, BaggingClassifier counts votes)"}};
    case GateFamily::kRf:
      return {{"n_estimators", "randint[100, 300]"},
              {"max_depth", "randint[3, 12]"},
              {"colsample_bynode", "uniform(0.1, 0.6)"},
              {"subsample", "uniform(0.5, 0.9)"},
              {"min_child_weight", "loguniform(0.5, 10)"}};
    case GateFamily::kGb:
      return {{"n_estimators", "randint[50, 300]"},
              {"learning_rate", "loguniform(0.01, 0.3)"},
              {"max_depth", "randint[2, 6]"},
              {"subsample", "uniform(0.5, 1.0)"},
              {"colsample_bytree", "uniform(0.5, 1.0)"},
              {"min_child_weight", "loguniform(0.5, 10)"}};
    case GateFamily::kKnn:
      return {{"n_neighbors", "randint[1, 50]"}, {"weights", "choice(uniform, distance)"}, {"p", "choice(1, 2)"}};
    case GateFamily::kMlp:
      return {{"hidden_layer_sizes", "choice([32], [64], [100], [64, 32])"},
              {"alpha", "loguniform(1e-5, 1e-1)"},
              {"learning_rate_init", "loguniform(1e-4, 1e-2)"}};
  }
  return nlohmann::json::object();
}

}  // namespace grace::eval
