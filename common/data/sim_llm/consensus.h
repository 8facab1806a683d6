// The twin's consensus model (common/data/twin.h): how appropriate people
// on the whole find an action in a scene. The simulated LLM answers from it
// and the twin's annotators depart from it, so it lives with the simulated
// LLM, which serving links without the twin generator.
//
// Every scene has seven category readings c_k in [-1, 1] (SceneReadings),
// one per explanation category, computed from its features and robot
// (people close -> robot_proximity < 0, sofa/music -> human_state < 0,
// children/animals near -> safety < 0, ...). The consensus of action a is
// offset[a] + gain[a] * sum_k sensitivity[a][k] * c_k, clamped to [1, 5];
// offsets and gains were fitted so the twin's per-action mean/std match
// real MANNERS-DB.
#pragma once

#include <span>

#include "common/core/explanation.h"
#include "common/core/schema.h"

namespace grace::data {

// Category readings c_k in [-1, 1], Categories() order; + = the positive
// pole (available, safe, facing, big, capable, far, empty).
core::Labels SceneReadings(const core::Scene& scene);

// The scene's consensus appropriateness of an action in [1, 5] (not
// rounded): a deterministic function of features, robot and action, usable
// at serving time on any raw (not normalised) scene. 3 for kUnspecified.
double ConsensusScore(const core::Scene& scene, core::Action action);

// The parts, by action index (core::Action - 1) and category index, for the
// twin's annotators: the consensus before clamping, and how much one
// category reading moves one action's consensus.
double UnclampedConsensus(const core::Labels& readings, int action_index);
double ConsensusSensitivity(int action_index, int category_index);
// Per action index, for the twin's manifest.
std::span<const double> ConsensusOffsets();
std::span<const double> ConsensusGains();

}  // namespace grace::data
