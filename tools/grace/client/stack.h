// The four GRACE services on loopback as child processes: gate, llm and
// autoencoder replicas first, then the orchestrator pointing at them.
// `grace up`, `grace bench assess --stack`, the demo and the integration
// tests all start the stack through here.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "tools/grace/client/process.h"

namespace grace::client {

// Where the service binaries are: $GRACE_BIN_DIR, else the build directory
// this `grace` binary sits in (build/tools/grace -> build).
std::string DefaultBinDir();
std::string ServiceBinary(const std::string& bin_dir, std::string_view service);  // "gate", "llm", "autoencoder", "orchestrator"

struct StackOptions {
  std::string bin_dir;   // build directory
  std::string work_dir;  // port files and logs
  std::string gate_model;
  std::string autoencoder_model;
  // Backend flags for grace-llm, e.g. {"--backend", "sim", "--sim-preset", "flan-t5-xxl"}.
  std::vector<std::string> llm_args;
  std::vector<std::string> orchestrator_args;  // extra flags
  int gate_replicas = 1;
  int llm_replicas = 1;
  int autoencoder_replicas = 1;
  // Fixed default ports (7100-7103, 9100-9103) instead of ephemeral ones;
  // replicas beyond the first always get ephemeral ports.
  bool fixed_ports = false;
  bool detach = false;
  std::string log_level = "info";
  std::chrono::milliseconds ready_timeout{90000};
  // A `grace certs --tokens` directory (common/security/stack_credentials.h):
  // when set, every service serves mutual TLS with its own certificate and
  // checks DIR/tokens.txt, and the orchestrator presents its certificate to
  // the backends (which grant that name only `internal`).
  std::string credentials_dir;
  std::vector<int> cpus;  // every service's CPUs (ProcessSpec::cpus); empty: all
};

class Stack {
 public:
  // Starts everything and waits for health; on failure stops what started.
  static StatusOr<std::unique_ptr<Stack>> Start(const StackOptions& options);
  // Adopts a detached stack from its state file.
  static StatusOr<std::unique_ptr<Stack>> FromStateFile(const std::string& path);
  ~Stack();  // Stop()

  // Orchestrator first (it drains its in-flight calls), then the backends.
  void Stop(std::chrono::milliseconds grace = std::chrono::milliseconds(15000));
  // Hands the processes over (detach): the destructor no longer stops them.
  void Release();

  ServiceProcess& orchestrator() { return *orchestrator_; }
  std::vector<std::unique_ptr<ServiceProcess>>& gates() { return gates_; }
  std::vector<std::unique_ptr<ServiceProcess>>& llms() { return llms_; }
  std::vector<std::unique_ptr<ServiceProcess>>& autoencoders() { return autoencoders_; }
  std::vector<ServiceProcess*> All();

  // {"services": [...]} and, for a TLS stack, what a client needs:
  // orchestrator, tls_ca, tls_client_cert, tls_client_key, token_file,
  // admin_token_file.
  nlohmann::json State() const;
  // The client side of a TLS stack (CA, client certificate, client token);
  // plaintext options for a plaintext stack.
  rpc::ChannelSecurityOptions ClientSecurity() const;
  Status WriteStateFile(const std::string& path) const;
  std::string Describe() const;  // addresses and metrics URLs, one line each

 private:
  Stack() = default;
  std::vector<std::unique_ptr<ServiceProcess>> gates_, llms_, autoencoders_;
  std::unique_ptr<ServiceProcess> orchestrator_;
  std::string credentials_dir_;
  bool released_ = false;
};

// Comma-separated gRPC addresses of a replica set.
std::string AddressList(const std::vector<std::unique_ptr<ServiceProcess>>& replicas);

}  // namespace grace::client
