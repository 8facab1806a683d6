#include "tools/grace/client/stack_flags.h"

#include <filesystem>
#include <iostream>

#include "common/security/stack_credentials.h"
#include "tools/grace/client/cpu_affinity.h"

namespace grace::client {

namespace fs = std::filesystem;

void AddStackFlags(CLI::App* cmd, StackFlags& a) {
  cmd->add_option("--dir", a.dir, "Working directory: artifacts, logs, port and state files")->capture_default_str();
  cmd->add_option("--data", a.data,
                  "Training data: real (MANNERS-DB: gate on the real scenes, autoencoder on the SYNTHETIC twin's "
                  "8-action MANNERS-DB view), twin (MANNERS-DB+ twin, 9 actions), a file or a directory "
                  "(default: real when present, else twin)");
  cmd->add_option("--gate-model", a.gate_model, "Gate artifact (default DIR/gate.model, trained when missing or made for the other scene kind; a named one must fit the data)");
  cmd->add_option("--autoencoder-model", a.autoencoder_model, "Autoencoder artifact (default DIR/autoencoder.model, trained when missing or made for the other scene kind; a named one must fit the data)");
  cmd->add_option("--llm-backend", a.llm_backend,
                  "sim, replay or auto (replay of the real flan-t5 answers with real data, else sim)")
      ->check(CLI::IsMember({"auto", "sim", "replay"}))
      ->capture_default_str();
  cmd->add_option("--sim-preset", a.sim_preset, "Simulated LLM preset (sim backend)")->capture_default_str();
  cmd->add_option("--replay", a.replay, "Result file for the replay backend (default: manners_db_t5_results.csv)");
  cmd->add_option("--cache-l2", a.cache_l2, "grace-llm L2 cache: none, sqlite:PATH or redis://HOST:PORT");
  cmd->add_option("--llm-arg", a.llm_args, "Extra flag for grace-llm; repeat (e.g. --llm-arg=--cache-l1-entries=200000)");
  cmd->add_option("--orchestrator-arg", a.orchestrator_args,
                  "Extra flag for grace-orchestrator; repeat (e.g. --orchestrator-arg=--ask-rate=1)");
  cmd->add_option("--replicas", a.replicas, "Replicas of gate, llm and autoencoder each")->check(CLI::Range(1, 8));
  cmd->add_flag("--train-cv", a.train_cv, "Run the gate's nested CV when training (slower; fills cv_metrics)");
  cmd->add_flag("--fixed-ports", a.fixed_ports, "Default ports 7100-7103 / 9100-9103 instead of free ones");
  cmd->add_option("--bin-dir", a.bin_dir, "Build directory holding services/*/grace-* (default: this grace's)");
  cmd->add_option("--log-level", a.log_level, "Log level of the services")->capture_default_str();
  cmd->add_flag("--tls", a.tls,
                "Mutual TLS on every hop and bearer tokens for clients: certificates and tokens are made in "
                "--certs-dir (kept when already there)");
  cmd->add_option("--service-cpus", a.service_cpus,
                  "CPUs the services run on, e.g. 0 or 0-1 (default: all; a bench sets it apart from --client-cpus)");
  cmd->add_option("--certs-dir", a.certs_dir, "Where --tls keeps the CA, certificates and tokens (default DIR/certs)");
}

StatusOr<std::unique_ptr<Stack>> BringUp(const StackFlags& a, DataChoice* data_out) {
  std::error_code ec;
  fs::create_directories(a.dir, ec);
  const std::string dir = fs::absolute(a.dir).string();
  const std::string self = SelfExecutable();
  GRACE_ASSIGN_OR_RETURN(const DataChoice data, ChooseData(a.data, dir, self));
  std::cerr << "data: " << data.description << "\n";
  TrainPlan plan;
  plan.grace_binary = self;
  plan.work_dir = dir;
  plan.data = data;
  plan.sim_preset = a.sim_preset;
  if (!a.train_cv) plan.gate_extra = {"--no-cv"};
  StackOptions o;
  o.bin_dir = a.bin_dir.empty() ? DefaultBinDir() : a.bin_dir;
  o.work_dir = dir;
  o.gate_model = a.gate_model.empty() ? dir + "/gate.model" : a.gate_model;
  o.autoencoder_model = a.autoencoder_model.empty() ? dir + "/autoencoder.model" : a.autoencoder_model;
  std::cerr << "serving " << KindDescription(data.kind) << " scenes; gate and autoencoder are trained for them\n";
  // Default artifacts trained for the other kind of scene (say, a --dir
  // that served the twin before) are retrained; named ones are refused.
  plan.replace_mismatched = a.gate_model.empty();
  GRACE_RETURN_IF_ERROR(EnsureGateArtifact(plan, o.gate_model));
  plan.replace_mismatched = a.autoencoder_model.empty();
  GRACE_RETURN_IF_ERROR(EnsureAutoencoderArtifact(plan, o.autoencoder_model));
  for (const auto& [what, path] : {std::pair{"gate", o.gate_model}, std::pair{"autoencoder", o.autoencoder_model}}) {
    auto info = ReadArtifactInfo(path);
    std::cerr << what << ": " << path << " (" << (info.ok() ? info->ToString() : info.status().message()) << ")\n";
  }
  std::string backend = a.llm_backend;
  if (backend == "auto") backend = data.real && !data.llm_results.empty() ? "replay" : "sim";
  o.llm_args = {"--backend", backend};
  if (backend == "replay") {
    const std::string replay = a.replay.empty() ? data.llm_results : a.replay;
    if (replay.empty()) return InvalidArgument("--llm-backend replay needs --replay FILE");
    o.llm_args.insert(o.llm_args.end(), {"--replay", replay});
    std::cerr << "llm: replay of " << replay << "\n";
  } else {
    o.llm_args.insert(o.llm_args.end(), {"--sim-preset", a.sim_preset});
    std::cerr << "llm: simulated (" << a.sim_preset << ", demos and load tests only)\n";
  }
  if (!a.cache_l2.empty()) o.llm_args.insert(o.llm_args.end(), {"--cache-l2", a.cache_l2});
  o.llm_args.insert(o.llm_args.end(), a.llm_args.begin(), a.llm_args.end());
  o.orchestrator_args.insert(o.orchestrator_args.end(), a.orchestrator_args.begin(), a.orchestrator_args.end());
  o.gate_replicas = o.llm_replicas = o.autoencoder_replicas = a.replicas;
  o.fixed_ports = a.fixed_ports;
  o.detach = a.detach;
  o.log_level = a.log_level;
  if (!a.service_cpus.empty()) {
    GRACE_ASSIGN_OR_RETURN(o.cpus, ParseCpuList(a.service_cpus, "--service-cpus"));
    std::cerr << "services bound to CPUs " << CpuListText(o.cpus) << "\n";
  }
  if (a.tls) {
    security::StackCredentialOptions credentials;
    credentials.dir = a.certs_dir.empty() ? dir + "/certs" : fs::absolute(a.certs_dir).string();
    credentials.tokens = true;
    GRACE_ASSIGN_OR_RETURN(const security::StackCredentialPaths paths, security::WriteStackCredentials(credentials));
    std::cerr << "tls: mutual TLS on every hop, CA " << paths.ca << ", tokens in " << paths.tokens << "\n";
    o.credentials_dir = paths.dir;
  } else if (!a.certs_dir.empty()) {
    return InvalidArgument("--certs-dir needs --tls");
  }
  if (data_out) *data_out = data;
  return Stack::Start(o);
}

}  // namespace grace::client
