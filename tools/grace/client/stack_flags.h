// The flags of a local four-service stack (`grace up`, `grace bench assess
// --stack`) and bringing one up: choose the data, train the artifacts that
// are missing, start gate, llm, autoencoder and orchestrator.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/core/status.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/client/stack.h"

namespace grace::client {

struct StackFlags {
  std::string dir = "grace-stack", data, gate_model, autoencoder_model, llm_backend = "auto", sim_preset = "flan-t5-xxl",
              replay, cache_l2, bin_dir, log_level = "warn", certs_dir, service_cpus;
  std::vector<std::string> llm_args, orchestrator_args;
  int replicas = 1;
  bool fixed_ports = false, detach = false, train_cv = false, tls = false;
};

// --dir, --data, --gate-model, --autoencoder-model, --llm-backend, --tls,
// --certs-dir, ...
void AddStackFlags(CLI::App* cmd, StackFlags& flags);

// Trains what is missing and starts the four services; with --tls first
// makes (or reuses) the certificates and tokens in --certs-dir. data_out (may be
// null) gets the data the stack serves.
StatusOr<std::unique_ptr<Stack>> BringUp(const StackFlags& flags, DataChoice* data_out);

}  // namespace grace::client
