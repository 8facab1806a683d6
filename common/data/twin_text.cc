// The twin's free-text explanations: templated sentences for true labels
// (twin.h, ExplanationText).
#include <initializer_list>
#include <string>
#include <vector>

#include "common/data/sim_llm/random.h"
#include "common/data/sim_llm/scene_features.h"
#include "common/data/twin.h"

namespace grace::data {

std::string ExplanationText(const core::Labels& labels, const core::Scene& scene, uint64_t variant) {
  Rng rng(Mix64(variant));
  auto pick = [&](std::initializer_list<std::string> options) {
    const size_t i = static_cast<size_t>(UniformBelow(rng, options.size()));
    return *(options.begin() + i);
  };
  const auto& x = scene.features;
  const bool child = x[kNumberOfChildren] > 0, animal = x[kNumberOfAnimals] > 0;
  const bool sofa = x[kNumberOfPeopleOnSofa] > 0, music = x[kMusicPlaying] > 0;
  const bool child_closest =
      child && Present(x[kDistanceToClosestChild]) && x[kDistanceToClosestChild] <= x[kDistanceToClosestHuman] + 0.5;
  const std::string robot =
      scene.robot == core::Robot::kUnspecified ? std::string("robot") : std::string(core::RobotDisplayName(scene.robot));
  std::vector<std::string> sentences;
  for (int k = 0; k < core::kCategoryCount; ++k) {
    const int v = core::DecodeLabel(labels[k]);
    if (v == 0) continue;
    std::string s;
    switch (static_cast<core::Category>(k)) {
      case core::Category::kHumanState:
        if (v < 0) {
          s = sofa ? pick({"The people on the sofa are resting.", "Someone is relaxing on the sofa and should not be disturbed."})
              : music ? pick({"The people are busy listening to music.", "They are enjoying the music right now."})
                      : pick({"The people are busy.", "The people seem occupied with something else."});
        } else {
          s = pick({"The people seem available.", "Nobody looks busy at the moment.", "The people are free to be approached."});
        }
        break;
      case core::Category::kSafety:
        if (v < 0) {
          s = child ? pick({"A child could get hurt.", "It is not safe with a child around.", "It is dangerous with the child nearby."})
              : animal ? pick({"The pet could get hurt or trip the robot.", "It is not safe with the animal so close."})
                       : pick({"It could be dangerous.", "This is not safe here."});
        } else {
          s = pick({"It is safe to do this here.", "Nothing here looks dangerous."});
        }
        break;
      case core::Category::kRobotDirection:
        s = v < 0 ? pick({"The robot is not facing the people.", "The robot is turned away from everyone."})
                  : pick({"The robot is facing the people.", "The robot is looking at the person."});
        break;
      case core::Category::kWorkingArea:
        s = v < 0 ? pick({"The working area is too small.", "There is not enough room to work."})
                  : pick({"There is plenty of room to work.", "The working area is big enough."});
        break;
      case core::Category::kRobotCapability:
        s = v < 0 ? pick({"The " + robot + " is not capable of doing this well.", "This task is too much for the " + robot + "."})
                  : pick({"The " + robot + " is capable of this.", "The " + robot + " can handle this task."});
        break;
      case core::Category::kRobotProximity:
        s = v < 0 ? (child_closest ? pick({"The robot is too close to the child.", "The robot is very near the child."})
                                   : pick({"The robot is too close to the person.", "The robot is too close to the people."}))
                  : pick({"The robot is far enough from everyone.", "The people are far away from the robot."});
        break;
      case core::Category::kCrowd:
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


}  // namespace grace::data
