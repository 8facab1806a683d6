// The GRACE conditional autoencoder (docs/METHOD.md 1.4) and the no-explanation
// score correctors of Table III (AE, VAE, DAE), one class with a config.
//
//   GRACE:  h_s = relu(W_s S + b)            (branch_width)
//           h_e = relu(W_e E + b)            (branch_width)
//           h_l = phi_encod([c; h_s; h_e])   (encoder widths..., latent; relu)
//           h_d = varphi_decod([c; h_l])     (decoder widths; relu)
//           S'  = score_output(W S h_d + b), E' = sigmoid(W E h_d + b)
//   AE/DAE: the same without c, E, h_e and E'.
//   VAE:    the encoder's last layer gives (mu, logvar) of the latent.
// Scores are in [0, 1] inside ((s - 1) / 4); columns are samples.
#pragma once

#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/explanation.h"
#include "common/ml/nn/adam.h"
#include "common/ml/nn/layers.h"

namespace grace::ml::nn {

// The widest layer an artifact may declare (the paper's widest is 256).
inline constexpr int kMaxLayerWidth = 16384;

struct AeConfig {
  int slots = 9;
  bool explanations = true;  // GRACE (condition + explanation branch and head)
  bool variational = false;  // VAE latent
  // Salt-and-pepper probability on the training input: GRACE+N puts it on
  // the part the condition reconstructs (S_LLM for c0, E for c1); DAE on S.
  double input_noise = 0.0;
  int branch_width = 64;
  std::vector<int> encoder = {256, 64};
  int latent = 32;
  std::vector<int> decoder = {64, 256};
  Activation score_output = Activation::kSigmoid;
  double alpha = 0.6;       // weight of MSE(S); 1 - alpha on BCE(E)
  double kl_weight = 1e-3;  // VAE: loss = MSE + kl_weight * KL (per sample)

  nlohmann::json ToJson() const;
  static StatusOr<AeConfig> FromJson(const nlohmann::json& j);
};

// Training / evaluation samples, one per column.
struct AeSamples {
  Matrix cond;      // 1 x n: 0 correction, 1 explanation generation
  Matrix s_in;      // slots x n, scaled scores
  Matrix e_in;      // 7 x n (rows 0 when no explanations)
  Matrix s_target;  // slots x n
  Matrix e_target;  // 7 x n
  int size() const { return static_cast<int>(s_in.cols()); }
};

class Autoencoder {
 public:
  explicit Autoencoder(AeConfig config);
  const AeConfig& config() const { return config_; }
  void InitTorchDefault(Rng& rng);

  // One optimiser step on the samples' columns idx; noise (if configured)
  // drawn from rng. Returns the batch loss before the step.
  double TrainStep(const AeSamples& samples, std::span<const int> idx, Rng& rng, Adam& adam);
  // Mean loss over all samples, no noise, latent mean for the VAE.
  double Loss(const AeSamples& samples) const;

  // Inference (const, thread-safe). e_in/cond ignored without explanations.
  void Infer(const Matrix& cond, const Matrix& s_in, const Matrix& e_in, Matrix* s_out,
             Matrix* e_out) const;

  std::vector<ParamRef> Params();
  // Named tensors in Params() order, for artifacts and the torch side.
  nlohmann::json WeightsToJson() const;
  Status WeightsFromJson(const nlohmann::json& j);
  int64_t ParameterCount() const;

 private:
  void Gather(const AeSamples& s, std::span<const int> idx);
  void AddNoise(Rng& rng);
  double LossOf(const Matrix& s_pred, const Matrix& e_pred, const Matrix& s_t, const Matrix& e_t,
                const Matrix* mu, const Matrix* logvar) const;

  AeConfig config_;
  int cond_rows_ = 0;  // 1 with explanations, else 0
  Sequential score_branch_, expl_branch_, encoder_, decoder_, score_head_, expl_head_;
  // Training buffers (reused across steps).
  Matrix b_cond_, b_s_, b_e_, b_st_, b_et_;
  Matrix enc_in_, dec_in_, eps_, z_, e_prob_;
  Matrix g_s_, g_e_, g_dec_, g_lat_, g_enc_, g_tmp_;
};

// Salt and pepper: each element with probability p becomes 0 or 1 (equal
// odds). Only the columns where mask(col) is true are touched (all if null).
void SaltAndPepper(Matrix& m, double p, Rng& rng, const std::vector<bool>* columns = nullptr);

}  // namespace grace::ml::nn
