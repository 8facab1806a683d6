// Shared by the `grace data` subcommands (cmd_data.cc: inspect, synth;
// cmd_data_calibrate.cc: calibrate).
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "common/core/status.h"
#include "common/data/dataset.h"

namespace grace::cli {

struct SynthOptions {
  uint64_t seed = 1;
  std::string out;
  int scenes_per_robot = 1000;
  std::string real;
  bool generate = false;
  double explained_share = std::numeric_limits<double>::quiet_NaN();
  double disagreement_gain = std::numeric_limits<double>::quiet_NaN();
};

// Where the real MANNERS-DB is (the search order at the top of cmd_data.cc).
std::string DefaultMannersDbDir();
// Prints the status; the exit code (2 for bad input, else 1).
int DataFail(const Status& st);
// The twin the options describe, in memory.
StatusOr<data::Dataset> MakeTwin(const SynthOptions& o);
// `grace data calibrate`: the exit code (1 when a bound is missed).
int RunCalibrate(const SynthOptions& o, bool json, bool fit, bool fit_llm);

}  // namespace grace::cli
