#include "common/eval/interactive_eval.h"

#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include "common/eval/corrector_training.h"
#include "common/eval/gate_training.h"
#include "common/eval/regression_metrics.h"
#include "common/eval/weak_labels.h"
#include "common/ml/gate/gate_model.h"
#include "common/ml/nn/whatif.h"

namespace grace::eval {
namespace {

// The annotations listed, with only the scenes they use (re-indexed).
data::Dataset Subset(const data::Dataset& d, const std::vector<int>& annotations) {
  data::Dataset out;
  out.kind = d.kind;
  out.normalized = d.normalized;
  out.synthetic = d.synthetic;
  out.source = d.source;
  std::map<int, int> index;
  for (int a : annotations) {
    data::Annotation ann = d.annotations[static_cast<size_t>(a)];
    auto [it, added] = index.emplace(ann.scene_index, static_cast<int>(out.scenes.size()));
    if (added) out.scenes.push_back(d.scenes[static_cast<size_t>(ann.scene_index)]);
    ann.scene_index = it->second;
    out.annotations.push_back(std::move(ann));
  }
  return out;
}

LlmScores SubsetLlm(const LlmScores& llm, const data::Dataset& full, const data::Dataset& sub,
                    const std::vector<int>& annotations) {
  LlmScores out;
  out.name = llm.name;
  out.synthetic = llm.synthetic;
  out.per_scene.resize(sub.scenes.size());
  for (size_t i = 0; i < annotations.size(); ++i) {
    const int full_scene = full.annotations[static_cast<size_t>(annotations[i])].scene_index;
    out.per_scene[static_cast<size_t>(sub.annotations[i].scene_index)] = llm.per_scene[static_cast<size_t>(full_scene)];
  }
  return out;
}

Eigen::RowVectorXf Row(const std::vector<double>& v) {
  Eigen::RowVectorXf r(static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) r(static_cast<Eigen::Index>(i)) = static_cast<float>(v[i]);
  return r;
}

Eigen::RowVectorXf Row(const core::Labels& l) {
  Eigen::RowVectorXf r(core::kCategoryCount);
  for (int c = 0; c < core::kCategoryCount; ++c) r(c) = static_cast<float>(l[c]);
  return r;
}

// Predictions and truths of (annotation, action) pairs.
struct Pairs {
  std::vector<double> truth, pred;
  void Add(const std::vector<double>& human, const Eigen::RowVectorXf& p) {
    for (size_t s = 0; s < human.size(); ++s) {
      truth.push_back(human[s]);
      pred.push_back(static_cast<double>(p(static_cast<Eigen::Index>(s))));
    }
  }
  nlohmann::json Json() const {
    return {{"rmse", Rmse(truth, pred)}, {"pcc", Pearson(truth, pred)}, {"pairs", truth.size()}};
  }
};

Eigen::RowVectorXf Correct(const ml::GraceModel& m, const Eigen::RowVectorXf& llm, const Eigen::RowVectorXf& labels) {
  return m.Correct(llm, labels).scores.row(0);
}

enum class Policy { kVoi, kRandom, kFixed, kOracle, kAnswerOracle };

}  // namespace

StatusOr<nlohmann::json> EvalInteractive(const data::Dataset& d, const LlmScores& llm,
                                         const InteractiveEvalOptions& o) {
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  if (!(o.test_annotator_share > 0 && o.test_annotator_share < 1)) {
    return InvalidArgument("--test-annotators " + std::to_string(o.test_annotator_share) + " must be in (0, 1)");
  }
  if (llm.per_scene.size() != d.scenes.size()) return InvalidArgument("LLM scores do not cover the dataset's scenes");
  // Annotations usable: explanation, annotator id, LLM scores.
  std::set<std::string> annotator_set;
  for (const auto& a : d.annotations) {
    if (a.explanation && !a.annotator_id.empty()) annotator_set.insert(a.annotator_id);
  }
  if (annotator_set.size() < 10) {
    return FailedPrecondition("the dataset has " + std::to_string(annotator_set.size()) +
                              " annotators with explanations; the interactive evaluation needs the twin's "
                              "per-annotator explanations (grace data twin)");
  }
  std::vector<std::string> annotators(annotator_set.begin(), annotator_set.end());
  std::mt19937_64 rng(o.seed);
  std::shuffle(annotators.begin(), annotators.end(), rng);
  const size_t n_test = std::max<size_t>(1, static_cast<size_t>(o.test_annotator_share * annotators.size()));
  const std::set<std::string> test_people(annotators.begin(), annotators.begin() + static_cast<std::ptrdiff_t>(n_test));
  std::set<int> test_scenes;
  for (const auto& a : d.annotations) {
    if (test_people.count(a.annotator_id)) test_scenes.insert(a.scene_index);
  }
  std::vector<int> train, test;
  for (int i = 0; i < static_cast<int>(d.annotations.size()); ++i) {
    const auto& a = d.annotations[static_cast<size_t>(i)];
    if (!a.explanation || llm.per_scene[static_cast<size_t>(a.scene_index)].empty()) continue;
    if (test_people.count(a.annotator_id)) {
      test.push_back(i);
    } else if (!test_scenes.count(a.scene_index)) {
      train.push_back(i);
    }
  }
  say("split: " + std::to_string(train.size()) + " training annotations, " + std::to_string(test.size()) +
      " test annotations of " + std::to_string(n_test) + " held-out annotators on " +
      std::to_string(test_scenes.size()) + " scenes");

  // The corrector, on the training part only.
  const data::Dataset train_set = Subset(d, train);
  const LlmScores train_llm = SubsetLlm(llm, d, train_set, train);
  TrainAeOptions ae;
  ae.approach = Approach::kGrace;
  ae.train.max_epochs = o.max_epochs;
  ae.train.seed = o.seed;
  ae.seed = o.seed;
  say("training the GRACE autoencoder (" + std::to_string(o.max_epochs) + " epochs at most)");
  GRACE_ASSIGN_OR_RETURN(std::unique_ptr<ml::GraceModel> model, TrainCorrector(train_set, train_llm, ae));

  // The gate (LR, the family that needs no search) and the memory's feature
  // space: its standardiser, fitted on the training scenes.
  GRACE_ASSIGN_OR_RETURN(const WeakLabels weak, ComputeWeakLabels(train_set, 10, o.seed));
  const Eigen::MatrixXd train_x = SceneFeatureMatrix(train_set);
  ml::FitOptions fit;
  fit.seed = o.seed;
  fit.balanced_class_weights = true;
  fit.probability = true;
  GRACE_ASSIGN_OR_RETURN(const ml::GateModel gate,
                         ml::GateModel::Fit(ml::GateSpec{ml::GateFamily::kLr, false}, nlohmann::json::object(),
                                            train_x, weak.label, fit));
  const Eigen::MatrixXd all_x = SceneFeatureMatrix(d);
  const Eigen::MatrixXd scaled = gate.scaler().Apply(all_x);
  const std::vector<double> p_uncertain = gate.PredictProbability(all_x);

  nlohmann::json out;
  out["synthetic"] = true;
  out["data"] = d.source;
  out["llm"] = llm.name;
  out["model_id"] = model->model_id();
  out["split"] = {{"held_out_annotators", n_test},
                  {"annotators", annotators.size()},
                  {"test_scenes", test_scenes.size()},
                  {"train_annotations", train.size()},
                  {"test_annotations", test.size()},
                  {"grouping", "held-out annotators with every scene they annotated; training uses neither"},
                  {"seed", o.seed}};

  // ---- Answer probabilities ----
  // The calibrations TrainCorrector fitted on its validation fold (scenes
  // of the training people the network did not fit), scored here on the
  // held-out people's answers.
  say("answer probabilities: calibration of the explanation head on the held-out annotations");
  const ml::AnswerCalibration head_rule;
  std::map<std::string, ml::AnswerCalibration> calibrations;
  nlohmann::json fit_notes = nlohmann::json::object();
  if (const auto it = model->metadata().find("answer_calibrations"); it != model->metadata().end()) {
    for (const char* name : {"temperature", "three_way"}) {
      if (!it->contains(name)) continue;
      auto c = ml::AnswerCalibration::FromJson((*it)[name]);
      if (c.ok()) {
        calibrations[name] = *c;
      } else {
        fit_notes[name] = (*it)[name].value("error", c.status().message());
      }
    }
  }
  {
    const std::vector<ml::AnswerSample> samples = AnswerSamples(*model, d, llm, test);
    nlohmann::json cal;
    cal["head"] = ml::AnswerReliability(head_rule, samples);
    for (const auto& [name, c] : calibrations) {
      cal[name] = ml::AnswerReliability(c, samples);
      cal[name]["fit"] = c.ToJson();
    }
    if (!fit_notes.empty()) cal["fit_errors"] = fit_notes;
    // The held-out answers per category: +1 pole, -1 pole, neither.
    nlohmann::json shares = nlohmann::json::object();
    std::array<std::array<int, 3>, core::kCategoryCount> counts{};
    for (const auto& x : samples) ++counts[static_cast<size_t>(x.category)][static_cast<size_t>(x.answer + 1)];
    for (int c = 0; c < core::kCategoryCount; ++c) {
      const auto& n = counts[static_cast<size_t>(c)];
      const double total = std::max(1, n[0] + n[1] + n[2]);
      shares[std::string(core::Categories()[static_cast<size_t>(c)].key)] = {
          {"positive", n[2] / total}, {"negative", n[0] / total}, {"neither", n[1] / total}};
    }
    cal["held_out_answer_shares"] = shares;
    cal["notes"] = "E'_c of the correction pass with nothing known (whatif's first pass) against the held-out "
                   "people's labels; calibrations fitted on the training's validation fold (scenes the network "
                   "did not fit); binary = P(+ | a pole is named), neither = P(label 0.5)";
    out["answer_calibration"] = cal;
  }

  // ---- Questions ----
  say("questions: value of information (variants) vs random vs fixed order vs the oracle");
  const Eigen::RowVectorXf neutral = Row(core::NeutralLabels());
  const int max_q = *std::max_element(o.question_counts.begin(), o.question_counts.end());
  struct PolicySpec {
    std::string name;
    Policy kind;
    const ml::AnswerCalibration* calibration = nullptr;
    ml::VoiCriterion criterion = ml::VoiCriterion::kExpectedChange;
    std::string description;
  };
  std::vector<PolicySpec> policies = {
      {"voi", Policy::kVoi, &head_rule, ml::VoiCriterion::kExpectedChange,
       "expected change (probability-weighted RMS change), the head's E'_c as P(+)"},
      {"random", Policy::kRandom, nullptr, {}, "a random order per annotation"},
      {"fixed", Policy::kFixed, nullptr, {}, "category order"},
      {"oracle", Policy::kOracle, nullptr, {},
       "the category whose true answer lowers this annotation's squared error most (greedy for k > 1): a "
       "bound for any selection rule with this model"},
      {"answer_oracle", Policy::kAnswerOracle, nullptr, {},
       "knows the person's answers but not their scores: the category whose true answer changes the scores most "
       "(a neither changes nothing): the bound for better answer probabilities under the expected-change rule"},
      {"voi_squared", Policy::kVoi, &head_rule, ml::VoiCriterion::kExpectedSquaredChange,
       "expected reduction of the expected squared error (probability-weighted MSE change), the head's E'_c"}};
  for (const auto& [name, c] : calibrations) {
    policies.push_back({"voi_" + name, Policy::kVoi, &c, ml::VoiCriterion::kExpectedChange,
                        "expected change, answer probabilities calibrated (" + name + ")"});
    policies.push_back({"voi_" + name + "_squared", Policy::kVoi, &c, ml::VoiCriterion::kExpectedSquaredChange,
                        "expected squared-error reduction, answer probabilities calibrated (" + name + ")"});
  }
  Pairs llm_pairs;
  std::vector<std::vector<Pairs>> curves(policies.size(), std::vector<Pairs>(static_cast<size_t>(max_q + 1)));
  std::vector<std::map<int, int>> first_category(policies.size());
  int oracle_first_no_gain = 0;
  std::mt19937_64 order_rng(o.seed + 17);
  auto squared_error = [](const std::vector<double>& human, const Eigen::RowVectorXf& p) {
    double e = 0;
    for (size_t s = 0; s < human.size(); ++s) {
      const double diff = human[s] - static_cast<double>(p(static_cast<Eigen::Index>(s)));
      e += diff * diff;
    }
    return e;
  };
  // The same one question asked of everybody, per category.
  std::vector<Pairs> single(core::kCategoryCount);
  for (int idx : test) {
    const auto& a = d.annotations[static_cast<size_t>(idx)];
    const Eigen::RowVectorXf s_llm = Row(llm.per_scene[static_cast<size_t>(a.scene_index)]);
    llm_pairs.Add(a.scores, s_llm);
    for (int c = 0; c < core::kCategoryCount; ++c) {
      Eigen::RowVectorXf one = neutral;
      one(c) = static_cast<float>((*a.explanation)[c]);
      single[static_cast<size_t>(c)].Add(a.scores, Correct(*model, s_llm, one));
    }
    // Drawn for every annotation whatever the policies, so the random
    // order is the same as before the other policies were added.
    std::vector<int> random_order(core::kCategoryCount);
    std::iota(random_order.begin(), random_order.end(), 0);
    std::shuffle(random_order.begin(), random_order.end(), order_rng);
    for (size_t pi = 0; pi < policies.size(); ++pi) {
      const PolicySpec& p = policies[pi];
      Eigen::RowVectorXf known = neutral;
      ml::AskedMask asked{};
      Eigen::RowVectorXf now = Correct(*model, s_llm, known);
      for (int k = 0; k <= max_q; ++k) {
        if (k > 0) {
          int c = 0;
          if (p.kind == Policy::kVoi) {
            ml::WhatifOptions wo;
            wo.calibration = p.calibration;
            wo.criterion = p.criterion;
            const ml::WhatifResult w = ml::WhatifScene(*model, s_llm, known, asked, wo);
            if (w.questions.empty()) break;
            c = static_cast<int>(w.questions.front().category);
          } else if (p.kind == Policy::kOracle) {
            double best = std::numeric_limits<double>::infinity();
            for (int cand = 0; cand < core::kCategoryCount; ++cand) {
              if (asked[static_cast<size_t>(cand)]) continue;
              Eigen::RowVectorXf trial = known;
              trial(cand) = static_cast<float>((*a.explanation)[cand]);
              const double e = squared_error(a.scores, Correct(*model, s_llm, trial));
              if (e < best) {  // ties: category order
                best = e;
                c = cand;
              }
            }
            if (k == 1 && !(best < squared_error(a.scores, now))) ++oracle_first_no_gain;
          } else if (p.kind == Policy::kAnswerOracle) {
            double most = -1;
            for (int cand = 0; cand < core::kCategoryCount; ++cand) {
              if (asked[static_cast<size_t>(cand)]) continue;
              Eigen::RowVectorXf trial = known;
              trial(cand) = static_cast<float>((*a.explanation)[cand]);
              const double change = static_cast<double>((Correct(*model, s_llm, trial) - now).squaredNorm());
              if (change > most) {  // ties: category order
                most = change;
                c = cand;
              }
            }
          } else {
            c = p.kind == Policy::kRandom ? random_order[static_cast<size_t>(k - 1)] : k - 1;
          }
          if (k == 1) ++first_category[pi][c];
          asked[static_cast<size_t>(c)] = true;
          known(c) = static_cast<float>((*a.explanation)[c]);  // the person's answer (0.5: "neither")
          now = Correct(*model, s_llm, known);
        }
        curves[pi][static_cast<size_t>(k)].Add(a.scores, now);
      }
    }
  }
  nlohmann::json q;
  q["llm_scores"] = llm_pairs.Json();
  q["question_counts"] = o.question_counts;
  q["policies"] = nlohmann::json::array();
  auto category_counts = [](const std::map<int, int>& m) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [c, n] : m) j[std::string(core::Categories()[static_cast<size_t>(c)].key)] = n;
    return j;
  };
  for (size_t pi = 0; pi < policies.size(); ++pi) {
    const auto& curve = curves[pi];
    const double r0 = Rmse(curve[0].truth, curve[0].pred);
    const double rfull = Rmse(curve[static_cast<size_t>(max_q)].truth, curve[static_cast<size_t>(max_q)].pred);
    auto share = [&](int k) {
      const double rk = Rmse(curve[static_cast<size_t>(k)].truth, curve[static_cast<size_t>(k)].pred);
      return (r0 - rfull) != 0 ? (r0 - rk) / (r0 - rfull) : 0.0;
    };
    nlohmann::json rows = nlohmann::json::array();
    for (int k : o.question_counts) {
      auto j = curve[static_cast<size_t>(k)].Json();
      j["questions"] = k;
      j["share_of_full_gain"] = share(k);
      rows.push_back(j);
    }
    nlohmann::json entry = {{"curve", rows},
                            {"first_question_share_of_full_gain", max_q >= 1 ? share(1) : 0.0},
                            {"first_question_by_category", category_counts(first_category[pi])},
                            {"rule", policies[pi].description}};
    if (policies[pi].kind == Policy::kOracle) entry["first_answer_lowers_no_error"] = oracle_first_no_gain;
    q[policies[pi].name] = entry;
    q["policies"].push_back(policies[pi].name);
  }
  q["voi_first_question_by_category"] = category_counts(first_category[0]);
  {
    const double r0 = Rmse(curves[0][0].truth, curves[0][0].pred);
    const double rfull = Rmse(curves[0][static_cast<size_t>(max_q)].truth, curves[0][static_cast<size_t>(max_q)].pred);
    nlohmann::json one = nlohmann::json::object();
    for (int c = 0; c < core::kCategoryCount; ++c) {
      auto j = single[static_cast<size_t>(c)].Json();
      const double r1 = Rmse(single[static_cast<size_t>(c)].truth, single[static_cast<size_t>(c)].pred);
      j["share_of_full_gain"] = (r0 - rfull) != 0 ? (r0 - r1) / (r0 - rfull) : 0.0;
      one[std::string(core::Categories()[static_cast<size_t>(c)].key)] = j;
    }
    q["same_first_question_for_everybody"] = one;
  }
  q["notes"] = "0 questions = the autoencoder's correction with every category unknown (0.5); 7 = the full "
               "explanation. A person's answer is their label for the category (0.5 when their explanation "
               "does not mention it). share_of_full_gain = (RMSE_0 - RMSE_k) / (RMSE_0 - RMSE_7).";
  out["questions"] = q;

  // ---- Memory ----
  say("memory: each held-out annotator's annotations replayed in order");
  std::map<std::string, std::vector<int>> by_person;
  for (int idx : test) by_person[d.annotations[static_cast<size_t>(idx)].annotator_id].push_back(idx);
  std::vector<Pairs> with_memory, without, full;
  std::vector<int> hits, tried;
  memory::RecallOptions recall = o.recall;
  recall.half_life_ms = o.half_life_steps > 0 ? static_cast<int64_t>(o.half_life_steps * 1000) : 0;
  for (auto& [person, list] : by_person) {
    // Time order: the twin has no clock; scene order stands in for it.
    std::sort(list.begin(), list.end(), [&](int x, int y) {
      return d.annotations[static_cast<size_t>(x)].scene_index < d.annotations[static_cast<size_t>(y)].scene_index;
    });
    std::vector<memory::MemoryRecord> remembered;
    for (size_t i = 0; i < list.size(); ++i) {
      const auto& a = d.annotations[static_cast<size_t>(list[i])];
      if (with_memory.size() <= i) {
        with_memory.resize(i + 1);
        without.resize(i + 1);
        full.resize(i + 1);
        hits.resize(i + 1, 0);
        tried.resize(i + 1, 0);
      }
      const Eigen::RowVectorXf s_llm = Row(llm.per_scene[static_cast<size_t>(a.scene_index)]);
      std::vector<double> features(static_cast<size_t>(scaled.cols()));
      for (Eigen::Index c = 0; c < scaled.cols(); ++c) features[static_cast<size_t>(c)] = scaled(a.scene_index, c);
      const auto recalled = memory::Recall(remembered, features, static_cast<int64_t>(i) * 1000, recall);
      ++tried[i];
      // Without an explanation the served answer is the LLM's scores.
      without[i].Add(a.scores, s_llm);
      if (recalled) {
        ++hits[i];
        with_memory[i].Add(a.scores, Correct(*model, s_llm, Row(recalled->labels)));
      } else {
        with_memory[i].Add(a.scores, s_llm);
      }
      full[i].Add(a.scores, Correct(*model, s_llm, Row(*a.explanation)));
      memory::MemoryRecord r;
      r.id = std::to_string(list[i]);
      r.user_id = person;
      r.features = features;
      r.labels = *a.explanation;
      r.created_unix_ms = static_cast<int64_t>(i) * 1000;
      remembered.push_back(std::move(r));
    }
  }
  nlohmann::json mem = nlohmann::json::array();
  Pairs all_with, all_without, all_full;
  int all_hits = 0, all_tried = 0;
  for (size_t i = 0; i < with_memory.size(); ++i) {
    if (tried[i] < 5) break;  // too few people with this many annotations
    mem.push_back({{"past_explanations", i},
                   {"people", tried[i]},
                   {"hit_rate", static_cast<double>(hits[i]) / tried[i]},
                   {"with_memory", with_memory[i].Json()},
                   {"without", without[i].Json()},
                   {"full_explanation", full[i].Json()}});
    auto append = [](Pairs& to, const Pairs& from) {
      to.truth.insert(to.truth.end(), from.truth.begin(), from.truth.end());
      to.pred.insert(to.pred.end(), from.pred.begin(), from.pred.end());
    };
    append(all_with, with_memory[i]);
    append(all_without, without[i]);
    append(all_full, full[i]);
    all_hits += hits[i];
    all_tried += tried[i];
  }
  out["memory"] = {{"curve", mem},
                   {"overall",
                    {{"with_memory", all_with.Json()},
                     {"without", all_without.Json()},
                     {"full_explanation", all_full.Json()},
                     {"hit_rate", all_tried ? static_cast<double>(all_hits) / all_tried : 0.0}}},
                   {"recall", {{"k", o.recall.k}, {"max_distance", o.recall.max_distance}, {"half_life_steps", o.half_life_steps}}},
                   {"notes", "without = the LLM scores (what a scene that asks gets before an answer); with memory "
                             "= the correction with the recalled labels on a hit, the LLM scores on a miss"}};

  // ---- Ask budget ----
  say("ask budget: RMSE against the share of scenes that ask");
  // Per scene: asks or not (an ask rate is a share of scenes).
  std::vector<int> scenes_by_p(test_scenes.begin(), test_scenes.end());
  std::stable_sort(scenes_by_p.begin(), scenes_by_p.end(),
                   [&](int x, int y) { return p_uncertain[static_cast<size_t>(x)] > p_uncertain[static_cast<size_t>(y)]; });
  int paper_asks = 0;
  for (int s : scenes_by_p) paper_asks += p_uncertain[static_cast<size_t>(s)] >= gate.threshold() ? 1 : 0;
  nlohmann::json budget = nlohmann::json::array();
  for (double rate : o.ask_rates) {
    const size_t asking = static_cast<size_t>(std::llround(rate * static_cast<double>(scenes_by_p.size())));
    const std::set<int> asks(scenes_by_p.begin(), scenes_by_p.begin() + static_cast<std::ptrdiff_t>(asking));
    Pairs pairs;
    for (int idx : test) {
      const auto& a = d.annotations[static_cast<size_t>(idx)];
      const Eigen::RowVectorXf s_llm = Row(llm.per_scene[static_cast<size_t>(a.scene_index)]);
      pairs.Add(a.scores, asks.count(a.scene_index) ? Correct(*model, s_llm, Row(*a.explanation)) : s_llm);
    }
    auto j = pairs.Json();
    j["ask_rate"] = rate;
    budget.push_back(j);
  }
  out["ask_budget"] = {{"curve", budget},
                       {"paper_threshold", gate.threshold()},
                       {"paper_ask_rate", scenes_by_p.empty() ? 0.0 : static_cast<double>(paper_asks) / scenes_by_p.size()},
                       {"gate", "logistic regression (balanced weights) on the training scenes' weak labels"},
                       {"notes", "scenes ask in order of p_uncertain; an asking scene gets the person's full "
                                 "explanation, the others the LLM scores"}};
  return out;
}

}  // namespace grace::eval
