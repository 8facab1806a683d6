// A tiny GRACE autoencoder artifact trained in the test on random data
// (a few epochs): enough to exercise the service, not to be accurate.
#pragma once

#include <random>
#include <string>

#include "common/ml/nn/grace_model.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/trainer.h"

namespace grace::testing {

inline std::unique_ptr<ml::GraceModel> TinyAe(const std::string& model_id, uint64_t seed,
                                              core::DatasetKind kind = core::DatasetKind::kMannersDb) {
  ml::nn::AeConfig config;
  config.slots = core::ActionSlotCount(kind);
  config.branch_width = 8;
  config.encoder = {16};
  config.latent = 4;
  config.decoder = {16};
  ml::nn::Autoencoder network(config);
  ml::nn::Rng rng(seed);
  network.InitTorchDefault(rng);
  const int n = 48;
  ml::nn::AeSamples samples;
  samples.cond = ml::nn::Matrix::Zero(1, n);
  // Drawn from the seeded rng (not Eigen's Random, which uses std::rand),
  // so the same seed gives the same model.
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  samples.s_in = ml::nn::Matrix::NullaryExpr(config.slots, n, [&] { return unit(rng); });
  samples.e_in = ml::nn::Matrix::NullaryExpr(core::kCategoryCount, n, [&] { return unit(rng); });
  for (int i = n / 2; i < n; ++i) samples.cond(0, i) = 1.0f;
  samples.s_target = samples.s_in;
  samples.e_target = samples.e_in;
  ml::nn::TrainOptions options;
  options.max_epochs = 3;
  options.batch_size = 16;
  options.seed = seed;
  ml::nn::Train(network, samples, samples, options);
  return ml::GraceModel::FromTrained(kind, std::move(network), {{"model_id", model_id}, {"variant", "grace"}});
}

inline void WriteTinyAe(const std::string& path, const std::string& model_id, uint64_t seed,
                        core::DatasetKind kind = core::DatasetKind::kMannersDb) {
  auto model = TinyAe(model_id, seed, kind);
  const std::string tmp = path + ".tmp";
  if (!model->Save(tmp).ok()) throw std::runtime_error("cannot write " + tmp);
  std::rename(tmp.c_str(), path.c_str());
}

}  // namespace grace::testing
