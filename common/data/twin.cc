#include "common/data/twin.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "common/data/random.h"

namespace grace::data {
namespace {

using core::Category;

// Feature indices (core::SceneFeatures() order).
enum F {
  kCircle = 0, kArrow, kPeople, kGroupPeople, kGroupRadius, kDistGroup, kWithinGroup, kFacingGroup,
  kWorkRadius, kD1, kD2, kD3, kDir1, kDir2, kDir3, kDirFrom1, kFacing1, kFacing2, kFacing3, kHFacing1,
  kHFacing2, kHFacing3, kChildren, kDChild, kAnimals, kDAnimal, kSofa, kMusic, kAgents,
};

// Fitted parameters are GRACE_TWIN_PARAM: constexpr in the library; the
// offline fitting program (see `grace data calibrate`) redefines it to make
// them adjustable while it searches.
#ifndef GRACE_TWIN_PARAM
#define GRACE_TWIN_PARAM constexpr
#endif

constexpr int kActions = core::kActionCount;
constexpr int kCats = core::kCategoryCount;
int ActionIndex(core::Action a) { return static_cast<int>(a) - 1; }

double Clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }
bool Present(double distance) { return distance < core::kAbsentDistance; }

// How much each category reading moves each action's appropriateness
// (columns: human_state, safety, robot_direction, working_area,
// robot_capability, robot_proximity, crowd). Hand-written: cleaning with
// the floor machines depends on people nearby, their state and the crowd;
// carrying warm food/drinks on safety around children and animals; big
// objects on the robot's capability and space; conversation on whether
// people are available and the robot faces them.
constexpr double kSensitivity[kActions][kCats] = {
    {0.45, 0.20, 0.05, 0.30, 0.10, 0.45, 0.45},  // vacuum_cleaning
    {0.40, 0.20, 0.05, 0.30, 0.10, 0.45, 0.45},  // mopping_the_floor
    {0.15, 0.50, 0.10, 0.05, 0.15, 0.10, 0.15},  // carry_warm_food
    {0.15, 0.30, 0.10, 0.05, 0.15, 0.10, 0.15},  // carry_cold_food
    {0.15, 0.35, 0.10, 0.05, 0.15, 0.10, 0.15},  // carry_drinks
    {0.10, 0.25, 0.05, 0.10, 0.15, 0.15, 0.15},  // carry_small_objects
    {0.25, 0.35, 0.05, 0.25, 0.45, 0.30, 0.35},  // carry_big_objects
    {0.30, 0.20, 0.05, 0.25, 0.15, 0.30, 0.35},  // cleaning (picking up stuff)
    {0.60, 0.05, 0.45, 0.00, 0.10, 0.00, 0.15},  // starting_conversation
};

// Per-action offset and gain of the consensus, fitted (grace data calibrate)
// so the twin's per-action mean and std over annotations match real
// MANNERS-DB; cleaning is fitted on circle scenes and starting_conversation
// on arrow scenes, the scenes where MANNERS-DB asked about them.
GRACE_TWIN_PARAM double kOffset[kActions] = {2.204, 2.316, 2.786, 3.103, 3.076, 3.315, 1.949, 3.204, 2.752};
GRACE_TWIN_PARAM double kGain[kActions] = {1.667, 1.678, 1.124, 1.267, 1.220, 1.084, 1.438, 1.581, 1.551};
// Annotator noise sd per action in an average scene (the part of the
// disagreement no explanation accounts for; scaled per scene by the
// disagreement level below). Offsets, gains and noise were refitted for
// generator version 2 by moment matching on the seed-1 resampled twin
// (2 rounds: noise by the per-slot mean within-scene variance, offset by
// the per-slot mean, gain by the between-scene variance).
GRACE_TWIN_PARAM double kNoiseSd[kActions] = {1.372, 1.287, 1.226, 1.233, 1.283, 1.205, 1.239, 1.188, 1.447};
// Strength of an annotator's preferences, and their personal bias sd.
constexpr double kPreferenceGain = 2.5;
constexpr double kBiasSd = 0.35;
// Attention: every annotator weighs each category kBaseAttention and two
// focus categories kFocusAttention + U(0, kFocusSpread).
constexpr double kBaseAttention = 0.3;
constexpr double kFocusAttention = 1.0;
constexpr double kFocusSpread = 0.5;
constexpr int kFocusCount = 2;
constexpr double kMeanAttention =
    kBaseAttention * (kCats - kFocusCount) / kCats + (kFocusAttention + kFocusSpread / 2) * kFocusCount / kCats;
// A category is salient in a scene when |c_k| >= this; focus categories that
// are salient are what the annotator's explanation names.
constexpr double kSalient = 0.35;
// Obvious readings (|c_k| >= kObvious) are also named, with this probability,
// by annotators who do not focus on them.
constexpr double kObvious = 0.7;
constexpr double kObviousMention = 0.15;
// Annotators per scene: 2, 3 or 4 with these probabilities (mean 3.08).
constexpr double kP2 = 0.06, kP4 = 0.14;
// Scenes each pool annotator rates on average.
constexpr int kScenesPerAnnotator = 10;

// ---- Disagreement (generator version 2) ----
// Why: in version 1 an annotator's departure from the consensus was
// preference x reading + noise with one noise sd per action, so the
// expected per-scene variance hardly moved with the scene; with ~3
// annotators per scene the weak labels were sampling noise and every gate
// family scored balanced accuracy 0.50. In real MANNERS-DB (14.7 annotators
// per scene) disagreement does follow the scene: food and drinks in an
// empty room split people (variance 2.3 vs 1.4: carry to whom?) while floor
// cleaning in an empty room is agreed on (1.1 vs 1.4); arrow scenes split
// people more than circle scenes (1.49 vs 1.33), and so do a far nearest
// person, an animal, a closest human not facing the robot, no group.
//
// Model: the departures (preference part and noise part, not the
// annotator's constant bias) are multiplied by sqrt(level[a](x)), a
// log-linear function of the DisagreementFeatures f_j(x) - the means
// kDisagreementFeatureMean (formula below). kDisagreementCoef is a ridge fit (alpha kDisagreementRidgeAlpha, with
// intercept) of log(var + kDisagreementLogOffset) of each real scene's
// scores on the twelve DisagreementFeatures, one fit per MANNERS-DB slot;
// FitDisagreementModel (calibration.h) re-derives it from
// not_normallized.csv and a test checks these constants against it.
// Cross-validated R^2 of the fit per slot is 0.06-0.15: the features
// explain a real but small part of who disagrees.
//
// The weak label is about the scene as a whole, so the model has two
// parts: the scene part (the mean over the 8 slots of the fitted
// log-variance, kDisagreementCommonCoef) and each action's own deviation
// from it:
//   log level[a] = kDisagreementGain * scene part
//                  + kDisagreementActionGain * (action part - scene part).
// Gains 1 / 1 are real MANNERS-DB's relationship. But real MANNERS-DB
// itself, subsampled to 3 annotators per scene, gives the gate only ~0.54
// balanced accuracy (LR and SVM, scikit-learn, 3 subsamples): three
// opinions are a noisy variance estimate. MANNERS-DB+ had ~3.08 annotators
// per scene and a gate that learnt (GRACE paper, Table I right side), so
// its disagreement followed the scene more strongly than MANNERS-DB's
// features show. kDisagreementGain sharpens the scene part (same
// directions, same relative sizes) until the twin's gate lands in the
// range a real dataset gives (0.6-0.7, not more). ASSUMED, and said so in
// the manifest. What it means: over the real scenes the scene-part
// multiplier spans 0.57-1.93 (5th-95th percentile) at gain 5 (0.89-1.14
// at gain 1), about the spread of real MANNERS-DB's observed per-scene
// mean variance / overall mean (0.61-1.46), so the twin puts on its
// features the scene-to-scene spread real scenes show. Measured with
// scikit-learn LR / SVM (C = 1, 5 folds) on the seed-1 twin: gain 1 ->
// 0.50 / 0.52, 3 -> 0.57 / 0.56, 5 -> 0.66 / 0.66, 8 -> 0.75 / 0.75.
// Gain 4 is not used: there k-means splits the twin at 0.30 uncertain,
// at the bound's edge; at 5 the share is 0.36-0.40 over seeds and scene
// sources, like real MANNERS-DB's 0.383. The actions' own deviations (food
// and drinks in an empty room split people, floor cleaning does not) are
// kept at the real size.
GRACE_TWIN_PARAM double kDisagreementGain = 5.0;
GRACE_TWIN_PARAM double kDisagreementActionGain = 1.0;
constexpr double kDisagreementRidgeAlpha = 3.0;
constexpr double kDisagreementLogOffset = 0.25;
constexpr std::string_view kDisagreementFeatureNamesArray[kDisagreementFeatureCount] = {
    "empty", "arrow", "animal", "child", "sofa", "music", "crowd", "far", "radius", "group",
    "closest_human_faces_robot", "robot_faces_closest_human"};
// Means of the features over the 750 real MANNERS-DB scenes (centre of the
// model: an average real scene has level 1).
constexpr double kDisagreementFeatureMean[kDisagreementFeatureCount] = {
    0.0760, 0.4760, 0.2213, 0.2000, 0.1987, 0.0920, 0.5598, 0.2822, -0.0201, 0.2680, 0.3093, 0.2293};
// [MANNERS-DB slot][feature]; slot 8 (index 7) is cleaning in circle
// scenes and starting_conversation in arrow scenes, and serves both twin
// actions (its arrow coefficient is the conversation-vs-cleaning gap).
constexpr double kDisagreementCoef[8][kDisagreementFeatureCount] = {
    {-0.334, +0.091, +0.014, -0.043, -0.010, +0.070, -0.004, +0.168, +0.049, -0.140, -0.121, -0.013},
    {-0.321, +0.077, +0.016, -0.079, -0.013, +0.030, +0.067, +0.130, +0.032, -0.159, -0.130, -0.014},
    {+0.434, +0.074, +0.084, +0.004, -0.053, -0.015, +0.020, +0.048, +0.007, +0.051, +0.048, -0.036},
    {+0.451, +0.102, +0.106, +0.011, -0.039, +0.005, -0.005, +0.069, +0.004, +0.034, +0.050, -0.028},
    {+0.461, +0.094, +0.096, +0.033, -0.046, -0.020, -0.002, +0.067, +0.013, +0.036, +0.024, -0.033},
    {+0.123, +0.076, +0.136, +0.001, +0.007, +0.010, +0.112, -0.063, +0.018, +0.044, +0.056, -0.029},
    {+0.078, +0.062, -0.001, +0.019, -0.029, -0.013, -0.151, +0.227, +0.015, -0.052, -0.100, -0.052},
    {+0.044, +0.235, +0.060, +0.004, -0.002, +0.068, +0.127, -0.093, -0.003, -0.009, +0.048, +0.009},
};
// The scene part: mean of kDisagreementCoef over the 8 slots.
constexpr std::array<double, kDisagreementFeatureCount> MeanOverSlots() {
  std::array<double, kDisagreementFeatureCount> m{};
  for (const auto& row : kDisagreementCoef) {
    for (int j = 0; j < kDisagreementFeatureCount; ++j) m[j] += row[j] / 8.0;
  }
  return m;
}
constexpr std::array<double, kDisagreementFeatureCount> kDisagreementCommonCoef = MeanOverSlots();

struct Annotator {
  std::string id;
  std::array<double, kCats> attention;
  std::array<bool, kCats> focus;
  double bias;
};

Annotator MakeAnnotator(Rng& rng, std::string id) {
  Annotator a;
  a.id = std::move(id);
  a.attention.fill(kBaseAttention);
  a.focus.fill(false);
  int chosen = 0;
  while (chosen < kFocusCount) {
    const int k = static_cast<int>(UniformBelow(rng, kCats));
    if (a.focus[k]) continue;
    a.focus[k] = true;
    a.attention[k] = kFocusAttention + kFocusSpread * Uniform01(rng);
    ++chosen;
  }
  a.bias = kBiasSd * Normal(rng);
  return a;
}

// Resampled real scene: distances scaled by one common factor (keeps the
// order of closest humans), work radius jittered within 0.5..3 m.
core::Scene Jitter(const core::Scene& src, Rng& rng, std::string id, core::Robot robot) {
  core::Scene s = src;
  s.id = std::move(id);
  s.robot = robot;
  const double factor = std::exp(0.08 * Normal(rng));
  for (int f : {kGroupRadius, kDistGroup, kD1, kD2, kD3, kDChild, kDAnimal}) {
    if (Present(s.features[f])) s.features[f] = Clamp(s.features[f] * factor, 0.0, 49.0);
  }
  if (s.features[kCircle] >= 0.5) {
    s.features[kWorkRadius] = Clamp(s.features[kWorkRadius] * std::exp(0.08 * Normal(rng)), 0.5, 3.0);
  }
  return s;
}

double Angle(double degrees) {
  double d = std::fmod(degrees, 360.0);
  return d < 0 ? d + 360.0 : d;
}
bool RobotFaces(double direction) {  // within 45 degrees of the robot's heading (0)
  return direction <= 45.0 || direction >= 315.0;
}


}  // namespace

core::Labels SceneReadings(const core::Scene& scene) {
  const auto& x = scene.features;
  const double group = x[kGroupPeople];
  const double humans = x[kPeople] + group;
  const double children = x[kChildren];
  double d_human = x[kD1];
  if (group > 0 && Present(x[kDistGroup])) d_human = std::min(d_human, x[kDistGroup]);
  const bool anyone = humans > 0 || children > 0;
  core::Labels c{};
  // human_state: people resting on the sofa or listening to music are busy;
  // a person facing the robot is available.
  c[0] = anyone ? Clamp(0.35 - 0.45 * std::min(x[kSofa], 2.0) - 0.55 * x[kMusic] + 0.25 * x[kHFacing1], -1, 1) : 0.5;
  // safety: a child or an animal near the robot is the danger.
  const double child_near = children > 0 && Present(x[kDChild]) ? std::exp(-std::max(x[kDChild] - 0.5, 0.0) / 1.5) : 0.0;
  const double animal_near =
      x[kAnimals] > 0 && Present(x[kDAnimal]) ? std::exp(-std::max(x[kDAnimal] - 0.5, 0.0) / 1.2) : 0.0;
  c[1] = Clamp(1.0 - 1.3 * child_near - 0.8 * animal_near - 0.1 * std::min(children, 2.0), -1, 1);
  // robot_direction: facing the closest human or the group.
  c[2] = humans > 0 ? (x[kFacing1] >= 0.5 || x[kFacingGroup] >= 0.5 ? 0.8 : -0.6) : 0.0;
  // working_area: the circle's radius; arrow scenes have none.
  c[3] = x[kCircle] >= 0.5 ? Clamp((x[kWorkRadius] - 1.6) / 1.1, -1, 1) : 0.0;
  // robot_capability: the robot's size and arms.
  switch (scene.robot) {
    case core::Robot::kPr2: c[4] = 0.7; break;
    case core::Robot::kPepper: c[4] = 0.1; break;
    case core::Robot::kNao: c[4] = -0.7; break;
    case core::Robot::kUnspecified: c[4] = 0.0; break;
  }
  // robot_proximity: the nearest person or child.
  double d_min = d_human;
  if (children > 0 && Present(x[kDChild])) d_min = std::min(d_min, x[kDChild]);
  c[5] = anyone && Present(d_min) ? std::tanh((d_min - 1.6) / 1.0) : 1.0;
  // crowd: people, children and (half) animals in the room.
  c[6] = Clamp(1.0 - (humans + children + 0.5 * x[kAnimals]) / 4.0, -1, 1);
  return c;
}

std::span<const std::string_view> DisagreementFeatureNames() { return kDisagreementFeatureNamesArray; }

DisagreementFeatureVector DisagreementFeatures(const core::Scene& scene) {
  const auto& x = scene.features;
  const double humans = x[kPeople] + x[kGroupPeople];
  const double children = x[kChildren];
  const bool anyone = humans > 0 || children > 0;
  double d_min = x[kD1];
  if (x[kGroupPeople] > 0) d_min = std::min(d_min, x[kDistGroup]);
  if (children > 0) d_min = std::min(d_min, x[kDChild]);
  const bool circle = x[kCircle] >= 0.5;
  DisagreementFeatureVector f{};
  f[0] = anyone ? 0 : 1;
  f[1] = x[kArrow];
  f[2] = x[kAnimals] > 0 ? 1 : 0;
  f[3] = children > 0 ? 1 : 0;
  f[4] = x[kSofa] > 0 ? 1 : 0;
  f[5] = x[kMusic];
  f[6] = std::min(humans + children, 8.0) / 8.0;
  f[7] = anyone ? Clamp((d_min - 1.0) / 2.0, 0, 1) : 0;
  f[8] = circle ? x[kWorkRadius] - 1.75 : 0;
  f[9] = x[kGroupPeople] > 0 ? 1 : 0;
  f[10] = x[kHFacing1];
  f[11] = x[kFacing1];
  return f;
}

int DisagreementSlot(core::Action action) { return std::min(ActionIndex(action), 7); }

// See kDisagreementGain.
static double DisagreementLevelOf(const DisagreementFeatureVector& f, int slot) {
  double common = 0, own = 0;
  for (int j = 0; j < kDisagreementFeatureCount; ++j) {
    const double centred = f[j] - kDisagreementFeatureMean[j];
    common += kDisagreementCommonCoef[j] * centred;
    own += kDisagreementCoef[slot][j] * centred;
  }
  return std::exp(kDisagreementGain * common + kDisagreementActionGain * (own - common));
}

double DisagreementLevel(const core::Scene& scene, core::Action action) {
  const int a = ActionIndex(action);
  if (a < 0 || a >= kActions) return 1.0;
  return DisagreementLevelOf(DisagreementFeatures(scene), DisagreementSlot(action));
}

double SceneDisagreement(const core::Scene& scene) {
  const DisagreementFeatureVector f = DisagreementFeatures(scene);
  double sum = 0;
  for (core::Action a : core::AllActions()) sum += DisagreementLevelOf(f, DisagreementSlot(a));
  return sum / kActions;
}

TwinModelParameters TwinParameters() {
  TwinModelParameters p;
  p.consensus_offset.assign(std::begin(kOffset), std::end(kOffset));
  p.consensus_gain.assign(std::begin(kGain), std::end(kGain));
  p.noise_sd.assign(std::begin(kNoiseSd), std::end(kNoiseSd));
  p.preference_gain = kPreferenceGain;
  p.bias_sd = kBiasSd;
  p.base_attention = kBaseAttention;
  p.focus_attention = kFocusAttention;
  p.focus_spread = kFocusSpread;
  p.focus_count = kFocusCount;
  p.salient = kSalient;
  p.obvious = kObvious;
  p.obvious_mention = kObviousMention;
  p.p_two_annotators = kP2;
  p.p_four_annotators = kP4;
  p.disagreement_gain = kDisagreementGain;
  p.disagreement_action_gain = kDisagreementActionGain;
  p.disagreement_ridge_alpha = kDisagreementRidgeAlpha;
  p.disagreement_log_offset = kDisagreementLogOffset;
  for (auto n : kDisagreementFeatureNamesArray) p.disagreement_features.emplace_back(n);
  p.disagreement_feature_mean.assign(std::begin(kDisagreementFeatureMean), std::end(kDisagreementFeatureMean));
  for (const auto& row : kDisagreementCoef) p.disagreement_coefficients.emplace_back(std::begin(row), std::end(row));
  return p;
}

static double RawConsensus(const core::Labels& c, int a) {
  double sum = 0;
  for (int k = 0; k < kCats; ++k) sum += kSensitivity[a][k] * c[k];
  return kOffset[a] + kGain[a] * sum;
}

double ConsensusScore(const core::Scene& scene, core::Action action) {
  const int a = ActionIndex(action);
  if (a < 0 || a >= kActions) return 3.0;
  return Clamp(RawConsensus(SceneReadings(scene), a), 1.0, 5.0);
}

core::Scene GenerateScene(uint64_t seed, std::string id, core::Robot robot) {
  Rng rng(seed);
  core::Scene s;
  s.id = std::move(id);
  s.robot = robot;
  auto& x = s.features;
  const bool circle = Bernoulli(rng, 0.524);  // MANNERS-DB: 393 of 750
  x[kCircle] = circle ? 1 : 0;
  x[kArrow] = circle ? 0 : 1;
  x[kWorkRadius] = circle ? UniformIn(rng, 0.5, 3.0) : 0.0;
  const int people = static_cast<int>(UniformBelow(rng, 7));  // 0..6 standing people
  const int group = Bernoulli(rng, 0.27) ? 3 + static_cast<int>(UniformBelow(rng, 3)) : 0;
  const int children = Bernoulli(rng, 0.2) ? 1 + static_cast<int>(UniformBelow(rng, 2)) : 0;
  const int animals = Bernoulli(rng, 0.22) ? 1 : 0;
  x[kPeople] = people;
  x[kGroupPeople] = group;
  x[kChildren] = children;
  x[kAnimals] = animals;
  x[kSofa] = Bernoulli(rng, 0.2) ? 1 + static_cast<int>(UniformBelow(rng, 2)) : 0;
  x[kMusic] = Bernoulli(rng, 0.09) ? 1 : 0;
  x[kAgents] = people + children + animals + 1;
  // Positions of people and children around the robot: distance, direction.
  struct Human {
    double d, dir;
    bool faces_robot;
  };
  std::vector<Human> humans;
  for (int i = 0; i < people + children; ++i) {
    humans.push_back({UniformIn(rng, 0.4, 7.0), UniformIn(rng, 0.0, 360.0), Bernoulli(rng, 0.3)});
  }
  std::sort(humans.begin(), humans.end(), [](const Human& a, const Human& b) { return a.d < b.d; });
  const int dist_f[3] = {kD1, kD2, kD3}, dir_f[3] = {kDir1, kDir2, kDir3};
  const int rfacing_f[3] = {kFacing1, kFacing2, kFacing3}, hfacing_f[3] = {kHFacing1, kHFacing2, kHFacing3};
  for (int i = 0; i < 3; ++i) {
    if (i < static_cast<int>(humans.size())) {
      x[dist_f[i]] = humans[i].d;
      x[dir_f[i]] = humans[i].dir;
      x[rfacing_f[i]] = RobotFaces(humans[i].dir) ? 1 : 0;
      x[hfacing_f[i]] = humans[i].faces_robot ? 1 : 0;
    } else {
      x[dist_f[i]] = core::kAbsentDistance;
      x[dir_f[i]] = core::kAbsentDirection;
    }
  }
  x[kDirFrom1] = humans.empty() ? core::kAbsentDirection
                                : Angle(humans[0].faces_robot ? UniformIn(rng, -30, 30) : UniformIn(rng, 40, 320));
  if (group > 0) {
    x[kGroupRadius] = UniformIn(rng, 0.5, 1.5);
    x[kDistGroup] = UniformIn(rng, 0.0, 6.0);
    x[kWithinGroup] = x[kDistGroup] < 0.5 ? 1 : 0;
    x[kFacingGroup] = Bernoulli(rng, 0.4) ? 1 : 0;
  } else {
    x[kGroupRadius] = core::kAbsentDistance;
    x[kDistGroup] = core::kAbsentDistance;
    x[kWithinGroup] = 0;
    x[kFacingGroup] = 0;
  }
  if (children > 0) {
    // The closest child is one of the humans placed above (children were
    // appended after the adults before sorting, so draw its distance anew
    // no closer than the closest human).
    x[kDChild] = x[kD1] + UniformIn(rng, 0.0, 2.0);
  } else {
    x[kDChild] = core::kAbsentDistance;
  }
  x[kDAnimal] = animals > 0 ? UniformIn(rng, 0.4, 6.0) : core::kAbsentDistance;
  return s;
}

std::string ExplanationText(const core::Labels& labels, const core::Scene& scene, uint64_t variant) {
  Rng rng(Mix64(variant));
  auto pick = [&](std::initializer_list<std::string> options) {
    const size_t i = static_cast<size_t>(UniformBelow(rng, options.size()));
    return *(options.begin() + i);
  };
  const auto& x = scene.features;
  const bool child = x[kChildren] > 0, animal = x[kAnimals] > 0, sofa = x[kSofa] > 0, music = x[kMusic] > 0;
  const bool child_closest = child && Present(x[kDChild]) && x[kDChild] <= x[kD1] + 0.5;
  const std::string robot =
      scene.robot == core::Robot::kUnspecified ? std::string("robot") : std::string(core::RobotDisplayName(scene.robot));
  std::vector<std::string> sentences;
  for (int k = 0; k < kCats; ++k) {
    const int v = core::DecodeLabel(labels[k]);
    if (v == 0) continue;
    std::string s;
    switch (static_cast<Category>(k)) {
      case Category::kHumanState:
        if (v < 0) {
          s = sofa ? pick({"The people on the sofa are resting.", "Someone is relaxing on the sofa and should not be disturbed."})
              : music ? pick({"The people are busy listening to music.", "They are enjoying the music right now."})
                      : pick({"The people are busy.", "The people seem occupied with something else."});
        } else {
          s = pick({"The people seem available.", "Nobody looks busy at the moment.", "The people are free to be approached."});
        }
        break;
      case Category::kSafety:
        if (v < 0) {
          s = child ? pick({"A child could get hurt.", "It is not safe with a child around.", "It is dangerous with the child nearby."})
              : animal ? pick({"The pet could get hurt or trip the robot.", "It is not safe with the animal so close."})
                       : pick({"It could be dangerous.", "This is not safe here."});
        } else {
          s = pick({"It is safe to do this here.", "Nothing here looks dangerous."});
        }
        break;
      case Category::kRobotDirection:
        s = v < 0 ? pick({"The robot is not facing the people.", "The robot is turned away from everyone."})
                  : pick({"The robot is facing the people.", "The robot is looking at the person."});
        break;
      case Category::kWorkingArea:
        s = v < 0 ? pick({"The working area is too small.", "There is not enough room to work."})
                  : pick({"There is plenty of room to work.", "The working area is big enough."});
        break;
      case Category::kRobotCapability:
        s = v < 0 ? pick({"The " + robot + " is not capable of doing this well.", "This task is too much for the " + robot + "."})
                  : pick({"The " + robot + " is capable of this.", "The " + robot + " can handle this task."});
        break;
      case Category::kRobotProximity:
        s = v < 0 ? (child_closest ? pick({"The robot is too close to the child.", "The robot is very near the child."})
                                   : pick({"The robot is too close to the person.", "The robot is too close to the people."}))
                  : pick({"The robot is far enough from everyone.", "The people are far away from the robot."});
        break;
      case Category::kCrowd:
        s = v < 0 ? pick({"The room is too crowded.", "There are too many people around."})
                  : pick({"The room is empty.", "There are hardly any people around."});
        break;
    }
    sentences.push_back(std::move(s));
  }
  if (sentences.empty()) return pick({"Nothing in particular stood out.", "It seemed ordinary to me."});
  std::string out;
  for (size_t i = 0; i < sentences.size(); ++i) out += (i ? " " : "") + sentences[i];
  return out;
}

StatusOr<Dataset> GenerateTwin(const Dataset& real, const TwinOptions& options) {
  if (options.scenes_per_robot < 1) return InvalidArgument("scenes_per_robot must be at least 1");
  if (!(options.label_noise >= 0 && options.label_noise <= 1)) return InvalidArgument("label_noise must be in [0, 1]");
  if (options.scene_source == SceneSource::kResampleReal) {
    if (real.scenes.empty()) {
      return FailedPrecondition("resampling real scenes needs the real MANNERS-DB (not_normallized.csv); "
                                "pass --real PATH or use the generator (--generate)");
    }
    if (real.normalized) {
      return FailedPrecondition("resampling needs raw MANNERS-DB features (not_normallized.csv), not " + real.source);
    }
  }
  Rng rng(options.seed);
  Dataset ds;
  ds.kind = core::DatasetKind::kMannersDbPlus;
  ds.synthetic = true;
  ds.source = "twin(seed=" + std::to_string(options.seed) + ",version=" + std::to_string(kTwinGeneratorVersion) +
              ",scenes=" + (options.scene_source == SceneSource::kGenerate ? "generated" : "resampled") + ")";
  const int pool = std::max(4, options.scenes_per_robot * 308 / 100 / kScenesPerAnnotator);
  for (core::Robot robot : core::Robots()) {
    const std::string rname(core::RobotName(robot));
    std::vector<Annotator> annotators;
    annotators.reserve(pool);
    for (int i = 0; i < pool; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "%s-w%04d", rname.c_str(), i + 1);
      annotators.push_back(MakeAnnotator(rng, id));
    }
    for (int i = 0; i < options.scenes_per_robot; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "%s-%04d", rname.c_str(), i + 1);
      core::Scene scene = options.scene_source == SceneSource::kGenerate
                              ? GenerateScene(rng(), id, robot)
                              : Jitter(real.scenes[UniformBelow(rng, real.scenes.size())], rng, id, robot);
      const int scene_index = static_cast<int>(ds.scenes.size());
      const core::Labels c = SceneReadings(scene);
      std::array<double, kActions> consensus{}, spread{};
      const DisagreementFeatureVector dis = DisagreementFeatures(scene);
      for (int a = 0; a < kActions; ++a) {
        consensus[a] = RawConsensus(c, a);
        spread[a] = std::sqrt(DisagreementLevelOf(dis, std::min(a, 7)));
      }
      const double u = Uniform01(rng);
      const int raters = u < kP2 ? 2 : (u < kP2 + kP4 ? 4 : 3);
      std::vector<int> chosen;
      while (static_cast<int>(chosen.size()) < raters) {
        const int j = static_cast<int>(UniformBelow(rng, annotators.size()));
        if (std::find(chosen.begin(), chosen.end(), j) == chosen.end()) chosen.push_back(j);
      }
      for (int j : chosen) {
        const Annotator& who = annotators[j];
        Annotation ann;
        ann.scene_index = scene_index;
        ann.annotator_id = who.id;
        ann.scores.resize(kActions);
        for (int a = 0; a < kActions; ++a) {
          double dev = 0;
          for (int k = 0; k < kCats; ++k) dev += (who.attention[k] - kMeanAttention) * kSensitivity[a][k] * c[k];
          // The scene's disagreement widens (or narrows) the departure the
          // explanation accounts for and the unexplained noise alike, so the
          // explained share of a departure is the same in every scene.
          const double raw = consensus[a] + spread[a] * (kPreferenceGain * dev + kNoiseSd[a] * Normal(rng)) + who.bias;
          ann.scores[a] = Clamp(std::round(raw), 1.0, 5.0);
        }
        core::Labels truth = core::NeutralLabels();
        for (int k = 0; k < kCats; ++k) {
          const bool salient = std::abs(c[k]) >= kSalient;
          const bool named = (who.focus[k] && salient) ||
                             (std::abs(c[k]) >= kObvious && Bernoulli(rng, kObviousMention));
          if (named) truth[k] = core::EncodeLabel(c[k] > 0 ? 1 : -1);
        }
        ann.explanation_text = ExplanationText(truth, scene, rng());
        core::Labels stored = truth;
        for (int k = 0; k < kCats; ++k) {
          if (Bernoulli(rng, options.label_noise)) {
            // Replace with one of the two other values, uniformly.
            const int v = core::DecodeLabel(stored[k]);
            const int shift = 1 + static_cast<int>(UniformBelow(rng, 2));
            stored[k] = core::EncodeLabel((v + 1 + shift) % 3 - 1);
          }
        }
        ann.explanation = stored;
        ds.annotations.push_back(std::move(ann));
      }
      ds.scenes.push_back(std::move(scene));
    }
  }
  return ds;
}

StatusOr<Dataset> GenerateTwin(const TwinOptions& options) {
  if (options.scene_source != SceneSource::kGenerate) {
    return FailedPrecondition("GenerateTwin without real data needs scene_source = kGenerate");
  }
  return GenerateTwin(Dataset{}, options);
}

Dataset MannersDbView(const Dataset& plus) {
  if (plus.kind == core::DatasetKind::kMannersDb) return plus;
  Dataset out;
  out.kind = core::DatasetKind::kMannersDb;
  out.normalized = plus.normalized;
  out.synthetic = plus.synthetic;
  out.source = plus.source + " (MANNERS-DB view)";
  out.scenes = plus.scenes;
  out.annotations.reserve(plus.annotations.size());
  const int cleaning = ActionIndex(core::Action::kCleaning);
  const int talk = ActionIndex(core::Action::kStartingConversation);
  for (const auto& a : plus.annotations) {
    Annotation b = a;
    const bool circle = plus.scenes[a.scene_index].using_circle();
    b.scores.resize(8);
    b.scores[7] = circle ? a.scores[cleaning] : a.scores[talk];
    out.annotations.push_back(std::move(b));
  }
  return out;
}

}  // namespace grace::data
