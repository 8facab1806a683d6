// Internal: one factory per gate family (gate_<family>.cc). Use
// MakeClassifier from gate_model.h instead.
#pragma once

#include <array>
#include <initializer_list>
#include <memory>
#include <string>
#include <span>
#include <vector>

#include "common/ml/gate/gate_model.h"

namespace grace::ml::internal {

StatusOr<std::unique_ptr<Classifier>> MakeLogisticRegression(const HyperParams& params);
StatusOr<std::unique_ptr<Classifier>> MakeSvm(const HyperParams& params, bool bagging);
StatusOr<std::unique_ptr<Classifier>> MakeXgboost(const HyperParams& params, bool random_forest);
StatusOr<std::unique_ptr<Classifier>> MakeKnn(const HyperParams& params);
StatusOr<std::unique_ptr<Classifier>> MakeMlp(const HyperParams& params);

// n / (2 n_c) per class; {1, 1} if unbalanced weights are asked for.
std::array<double, 2> ClassWeights(std::span<const int> y, bool balanced);

// Reads hyper-parameters with checks; errors name the family and key.
class ParamReader {
 public:
  ParamReader(std::string_view family, const HyperParams& params);
  double Number(const char* key, double fallback, double min, double max);
  int Integer(const char* key, int fallback, int min, int max);
  std::string String(const char* key, const std::string& fallback, std::span<const char* const> allowed);
  std::vector<int> IntegerList(const char* key, const std::vector<int>& fallback, int min, int max);
  // Call last: unknown keys and the first bad value.
  Status Finish();

 private:
  std::string family_;
  const HyperParams& params_;
  std::vector<std::string> used_;
  Status error_;
};

// JSON helpers for payloads: a clear error when a key is missing or mistyped.
Status RequireKeys(const nlohmann::json& j, std::initializer_list<const char*> keys, std::string_view what);

}  // namespace grace::ml::internal
