#include "common/ml/nn/autoencoder.h"

#include <cmath>

#include "common/ml/nn/losses.h"
#include "common/ml/nn/tensor_io.h"

namespace grace::ml::nn {

namespace {

std::vector<Activation> Relus(size_t n) { return std::vector<Activation>(n, Activation::kRelu); }

// Standard normal from two uniforms (Box-Muller), deterministic per seed.
float StandardNormal(Rng& rng) {
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * (1.0 / 9007199254740993.0);
  const double u2 = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2));
}

}  // namespace

nlohmann::json AeConfig::ToJson() const {
  return {{"slots", slots},
          {"explanations", explanations},
          {"variational", variational},
          {"input_noise", input_noise},
          {"branch_width", branch_width},
          {"encoder", encoder},
          {"latent", latent},
          {"decoder", decoder},
          {"score_output", std::string(ActivationName(score_output))},
          {"alpha", alpha},
          {"kl_weight", kl_weight}};
}

StatusOr<AeConfig> AeConfig::FromJson(const nlohmann::json& j) {
  AeConfig c;
  try {
    c.slots = j.at("slots").get<int>();
    c.explanations = j.at("explanations").get<bool>();
    c.variational = j.at("variational").get<bool>();
    c.input_noise = j.at("input_noise").get<double>();
    c.branch_width = j.at("branch_width").get<int>();
    c.encoder = j.at("encoder").get<std::vector<int>>();
    c.latent = j.at("latent").get<int>();
    c.decoder = j.at("decoder").get<std::vector<int>>();
    auto act = ParseActivation(j.at("score_output").get<std::string>());
    if (!act.ok()) return act.status().WithContext("architecture.score_output");
    c.score_output = *act;
    c.alpha = j.at("alpha").get<double>();
    c.kl_weight = j.value("kl_weight", 1e-3);
  } catch (const nlohmann::json::exception& e) {
    return DataLoss(std::string("architecture: ") + e.what());
  }
  // Widths are bounded as well as positive: the network is allocated from
  // them before any tensor is read, so a width of 2^30 would abort on
  // bad_alloc instead of failing the load.
  const auto check = [&](const std::string& field, int w) -> Status {
    if (w < 1 || w > kMaxLayerWidth)
      return DataLoss("architecture." + field + " is " + std::to_string(w) + ", expected 1.." +
                      std::to_string(kMaxLayerWidth));
    return Status::Ok();
  };
  GRACE_RETURN_IF_ERROR(check("slots", c.slots));
  GRACE_RETURN_IF_ERROR(check("latent", c.latent));
  GRACE_RETURN_IF_ERROR(check("branch_width", c.branch_width));
  if (c.decoder.empty()) return DataLoss("architecture.decoder is empty");
  if (c.encoder.size() > 64 || c.decoder.size() > 64)
    return DataLoss("architecture: " + std::to_string(c.encoder.size()) + " encoder and " +
                    std::to_string(c.decoder.size()) + " decoder layers, expected at most 64 each");
  for (size_t i = 0; i < c.encoder.size(); ++i) GRACE_RETURN_IF_ERROR(check("encoder[" + std::to_string(i) + "]", c.encoder[i]));
  for (size_t i = 0; i < c.decoder.size(); ++i) GRACE_RETURN_IF_ERROR(check("decoder[" + std::to_string(i) + "]", c.decoder[i]));
  if (!std::isfinite(c.alpha) || !std::isfinite(c.input_noise) || !std::isfinite(c.kl_weight))
    return DataLoss("architecture: alpha, input_noise and kl_weight must be finite");
  return c;
}

Autoencoder::Autoencoder(AeConfig config) : config_(std::move(config)) {
  const int bw = config_.branch_width;
  cond_rows_ = config_.explanations ? 1 : 0;
  score_branch_ = Sequential({config_.slots, bw}, {Activation::kRelu});
  if (config_.explanations) expl_branch_ = Sequential({core::kCategoryCount, bw}, {Activation::kRelu});
  std::vector<int> enc = {cond_rows_ + bw + (config_.explanations ? bw : 0)};
  for (int w : config_.encoder) enc.push_back(w);
  enc.push_back(config_.variational ? 2 * config_.latent : config_.latent);
  std::vector<Activation> enc_act = Relus(enc.size() - 1);
  // The VAE's (mu, logvar) layer is linear; the plain latent is followed by
  // ReLU (it sits between two layers).
  if (config_.variational) enc_act.back() = Activation::kNone;
  encoder_ = Sequential(enc, enc_act);
  std::vector<int> dec = {cond_rows_ + config_.latent};
  for (int w : config_.decoder) dec.push_back(w);
  decoder_ = Sequential(dec, Relus(dec.size() - 1));
  score_head_ = Sequential({config_.decoder.back(), config_.slots}, {config_.score_output});
  if (config_.explanations)
    expl_head_ = Sequential({config_.decoder.back(), core::kCategoryCount}, {Activation::kNone});
}

void Autoencoder::InitTorchDefault(Rng& rng) {
  score_branch_.InitTorchDefault(rng);
  expl_branch_.InitTorchDefault(rng);
  encoder_.InitTorchDefault(rng);
  decoder_.InitTorchDefault(rng);
  score_head_.InitTorchDefault(rng);
  expl_head_.InitTorchDefault(rng);
}

std::vector<ParamRef> Autoencoder::Params() {
  std::vector<ParamRef> p;
  score_branch_.AppendParams(p, "score_branch");
  expl_branch_.AppendParams(p, "expl_branch");
  encoder_.AppendParams(p, "encoder");
  decoder_.AppendParams(p, "decoder");
  score_head_.AppendParams(p, "score_head");
  expl_head_.AppendParams(p, "expl_head");
  return p;
}

int64_t Autoencoder::ParameterCount() const {
  int64_t n = 0;
  for (auto& p : const_cast<Autoencoder*>(this)->Params()) n += p.size;
  return n;
}

nlohmann::json Autoencoder::WeightsToJson() const {
  nlohmann::json tensors = nlohmann::json::array();
  auto add = [&](const Sequential& s, const std::string& prefix) {
    for (size_t i = 0; i < s.layers().size(); ++i) {
      const Dense& d = s.layers()[i];
      const std::string base = prefix + "." + std::to_string(i);
      tensors.push_back(TensorToJson(base + ".weight", d.weight.data(), d.out(), d.in()));
      tensors.push_back(TensorToJson(base + ".bias", d.bias.data(), d.out(), 1));
    }
  };
  add(score_branch_, "score_branch");
  add(expl_branch_, "expl_branch");
  add(encoder_, "encoder");
  add(decoder_, "decoder");
  add(score_head_, "score_head");
  add(expl_head_, "expl_head");
  return {{"encoding", "base64-f32le-rowmajor"}, {"tensors", tensors}};
}

Status Autoencoder::WeightsFromJson(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("encoding") || j["encoding"] != "base64-f32le-rowmajor" || !j.contains("tensors"))
    return DataLoss("weights: expected encoding 'base64-f32le-rowmajor' and tensors");
  if (!j["tensors"].is_array()) return DataLoss("weights.tensors is " + std::string(j["tensors"].type_name()) + ", expected an array");
  std::map<std::string, const nlohmann::json*> by_name;
  for (size_t i = 0; i < j["tensors"].size(); ++i) {
    const auto& t = j["tensors"][i];
    if (!t.is_object() || !t.contains("name") || !t["name"].is_string())
      return DataLoss("weights.tensors[" + std::to_string(i) + "] has no string name");
    by_name[t["name"].get<std::string>()] = &t;
  }
  auto load = [&](Sequential& s, const std::string& prefix) -> Status {
    for (size_t i = 0; i < s.layers().size(); ++i) {
      Dense& d = s.layers()[i];
      const std::string base = prefix + "." + std::to_string(i);
      for (const char* part : {".weight", ".bias"}) {
        const std::string name = base + part;
        auto it = by_name.find(name);
        if (it == by_name.end()) return DataLoss("weights: missing tensor '" + name + "'");
        const bool w = std::string(part) == ".weight";
        GRACE_RETURN_IF_ERROR(TensorFromJson(*it->second, name, w ? d.weight.data() : d.bias.data(), d.out(),
                                             w ? d.in() : 1));
      }
    }
    return Status::Ok();
  };
  GRACE_RETURN_IF_ERROR(load(score_branch_, "score_branch"));
  GRACE_RETURN_IF_ERROR(load(expl_branch_, "expl_branch"));
  GRACE_RETURN_IF_ERROR(load(encoder_, "encoder"));
  GRACE_RETURN_IF_ERROR(load(decoder_, "decoder"));
  GRACE_RETURN_IF_ERROR(load(score_head_, "score_head"));
  GRACE_RETURN_IF_ERROR(load(expl_head_, "expl_head"));
  return Status::Ok();
}

void SaltAndPepper(Matrix& m, double p, Rng& rng, const std::vector<bool>* columns) {
  const uint64_t threshold = static_cast<uint64_t>(p * 18446744073709551615.0);
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    if (columns != nullptr && !(*columns)[c]) continue;
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      if (rng() < threshold) m(r, c) = (rng() & 1) ? 1.0f : 0.0f;
    }
  }
}

void Autoencoder::Gather(const AeSamples& s, std::span<const int> idx) {
  const Eigen::Index n = static_cast<Eigen::Index>(idx.size());
  b_s_.resize(s.s_in.rows(), n);
  b_st_.resize(s.s_target.rows(), n);
  if (config_.explanations) {
    b_cond_.resize(1, n);
    b_e_.resize(s.e_in.rows(), n);
    b_et_.resize(s.e_target.rows(), n);
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    const int c = idx[k];
    b_s_.col(k) = s.s_in.col(c);
    b_st_.col(k) = s.s_target.col(c);
    if (config_.explanations) {
      b_cond_(0, k) = s.cond(0, c);
      b_e_.col(k) = s.e_in.col(c);
      b_et_.col(k) = s.e_target.col(c);
    }
  }
}

void Autoencoder::AddNoise(Rng& rng) {
  if (config_.input_noise <= 0.0) return;
  if (!config_.explanations) {
    SaltAndPepper(b_s_, config_.input_noise, rng);
    return;
  }
  std::vector<bool> correction(b_s_.cols()), generation(b_s_.cols());
  for (Eigen::Index k = 0; k < b_s_.cols(); ++k) {
    correction[k] = b_cond_(0, k) < 0.5f;
    generation[k] = !correction[k];
  }
  SaltAndPepper(b_s_, config_.input_noise, rng, &correction);
  SaltAndPepper(b_e_, config_.input_noise, rng, &generation);
}

double Autoencoder::LossOf(const Matrix& s_pred, const Matrix& e_pred, const Matrix& s_t, const Matrix& e_t,
                           const Matrix* mu, const Matrix* logvar) const {
  double loss = MseLoss(s_pred, s_t, nullptr);
  if (config_.explanations)
    loss = config_.alpha * loss + (1.0 - config_.alpha) * BceLoss(e_pred, e_t, nullptr);
  if (config_.variational && mu != nullptr)
    loss += config_.kl_weight * GaussianKl(*mu, *logvar, nullptr, nullptr);
  return loss;
}

double Autoencoder::TrainStep(const AeSamples& samples, std::span<const int> idx, Rng& rng, Adam& adam) {
  Gather(samples, idx);
  AddNoise(rng);
  const Eigen::Index n = b_s_.cols();
  const int bw = config_.branch_width;
  const int lat = config_.latent;

  // Forward.
  const Matrix& hs = score_branch_.Forward(b_s_);
  enc_in_.resize(encoder_.in(), n);
  if (config_.explanations) {
    const Matrix& he = expl_branch_.Forward(b_e_);
    enc_in_.topRows(1) = b_cond_;
    enc_in_.middleRows(1, bw) = hs;
    enc_in_.bottomRows(bw) = he;
  } else {
    enc_in_ = hs;
  }
  const Matrix& enc_out = encoder_.Forward(enc_in_);
  dec_in_.resize(decoder_.in(), n);
  if (config_.variational) {
    eps_.resize(lat, n);
    for (Eigen::Index i = 0; i < eps_.size(); ++i) eps_.data()[i] = StandardNormal(rng);
    z_ = enc_out.topRows(lat).array() + (0.5f * enc_out.bottomRows(lat).array()).exp() * eps_.array();
    dec_in_.bottomRows(lat) = z_;
  } else {
    dec_in_.bottomRows(lat) = enc_out;
  }
  if (cond_rows_ > 0) dec_in_.topRows(1) = b_cond_;
  const Matrix& hd = decoder_.Forward(dec_in_);
  const Matrix& s_pred = score_head_.Forward(hd);

  // Loss and its gradient at the heads.
  double loss = MseLoss(s_pred, b_st_, &g_s_);
  if (config_.explanations) {
    const Matrix& logits = expl_head_.Forward(hd);
    e_prob_ = logits.array().logistic();
    const double bce = BceLossThroughSigmoid(e_prob_, b_et_, &g_e_);
    loss = config_.alpha * loss + (1.0 - config_.alpha) * bce;
    g_s_ *= static_cast<float>(config_.alpha);
    g_e_ *= static_cast<float>(1.0 - config_.alpha);
  }
  Matrix g_mu, g_logvar;
  if (config_.variational) {
    loss += config_.kl_weight * GaussianKl(enc_out.topRows(lat), enc_out.bottomRows(lat), &g_mu, &g_logvar);
  }

  // Backward.
  g_dec_ = score_head_.Backward(g_s_);
  if (config_.explanations) g_dec_ += expl_head_.Backward(g_e_);
  const Matrix& g_dec_in = decoder_.Backward(g_dec_);
  if (config_.variational) {
    const float kw = static_cast<float>(config_.kl_weight);
    g_enc_.resize(2 * lat, n);
    g_enc_.topRows(lat) = g_dec_in.bottomRows(lat) + kw * g_mu;
    g_enc_.bottomRows(lat) = (g_dec_in.bottomRows(lat).array() * eps_.array() * 0.5f *
                              (0.5f * enc_out.bottomRows(lat).array()).exp())
                                 .matrix() +
                             kw * g_logvar;
  } else {
    g_enc_ = g_dec_in.bottomRows(lat);
  }
  const Matrix& g_enc_in = encoder_.Backward(g_enc_);
  if (config_.explanations) {
    g_tmp_ = g_enc_in.middleRows(1, bw);
    g_lat_ = g_enc_in.bottomRows(bw);
    score_branch_.Backward(g_tmp_, false);
    expl_branch_.Backward(g_lat_, false);
  } else {
    g_tmp_ = g_enc_in;
    score_branch_.Backward(g_tmp_, false);
  }
  adam.Step();
  return loss;
}

void Autoencoder::Infer(const Matrix& cond, const Matrix& s_in, const Matrix& e_in, Matrix* s_out,
                        Matrix* e_out) const {
  const Eigen::Index n = s_in.cols();
  const int bw = config_.branch_width;
  const int lat = config_.latent;
  Matrix hs, enc_in(encoder_.in(), n), enc_out, dec_in(decoder_.in(), n), hd;
  score_branch_.Infer(s_in, hs);
  if (config_.explanations) {
    Matrix he;
    expl_branch_.Infer(e_in, he);
    enc_in.topRows(1) = cond;
    enc_in.middleRows(1, bw) = hs;
    enc_in.bottomRows(bw) = he;
  } else {
    enc_in = hs;
  }
  encoder_.Infer(enc_in, enc_out);
  // The VAE decodes the latent mean.
  dec_in.bottomRows(lat) = enc_out.topRows(lat);
  if (cond_rows_ > 0) dec_in.topRows(1) = cond;
  decoder_.Infer(dec_in, hd);
  if (s_out != nullptr) score_head_.Infer(hd, *s_out);
  if (e_out != nullptr) {
    if (config_.explanations) {
      expl_head_.Infer(hd, *e_out);
      *e_out = e_out->array().logistic();
    } else {
      e_out->setConstant(core::kCategoryCount, n, static_cast<float>(core::kNeutralLabel));
    }
  }
}

double Autoencoder::Loss(const AeSamples& samples) const {
  Matrix s_pred, e_pred;
  Infer(samples.cond, samples.s_in, samples.e_in, &s_pred, config_.explanations ? &e_pred : nullptr);
  if (!config_.variational) return LossOf(s_pred, e_pred, samples.s_target, samples.e_target, nullptr, nullptr);
  // The KL term needs the encoder's (mu, logvar): run the encoder again.
  Matrix hs, enc_out;
  score_branch_.Infer(samples.s_in, hs);
  encoder_.Infer(hs, enc_out);
  const Matrix mu = enc_out.topRows(config_.latent), logvar = enc_out.bottomRows(config_.latent);
  return LossOf(s_pred, e_pred, samples.s_target, samples.e_target, &mu, &logvar);
}

}  // namespace grace::ml::nn
