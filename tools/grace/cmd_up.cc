// `grace up` / `grace down`: the four services on loopback (training the
// artifacts that are missing first), in the foreground or detached.
#include <signal.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/stack_flags.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

namespace fs = std::filesystem;

// How to call the stack: a grace command and, for a TLS stack, a Python
// grpcio snippet with the stack's CA, client certificate and token.
void PrintHowToCall(const client::Stack& stack, const std::string& state_file) {
  const nlohmann::json s = stack.State();
  const std::string address = s.value("orchestrator", std::string());
  if (!s.contains("tls_ca")) {
    std::cout << "try:  grace assess --orchestrator " << address
              << " --features ...   |   grace batch --orchestrator " << address << " --in FILE --out out.jsonl\n";
    return;
  }
  std::cout << "mutual TLS on every hop; clients need the CA, a client certificate and a token (all in " << state_file
            << "):\n"
            << "try:  grace assess --stack " << state_file << " --features ...   |   grace batch --stack " << state_file
            << " --in FILE --out out.jsonl\n"
            << "      (or --orchestrator " << address << " --tls-ca " << s["tls_ca"].get<std::string>()
            << " --tls-client-cert " << s["tls_client_cert"].get<std::string>() << " --tls-client-key "
            << s["tls_client_key"].get<std::string>() << " --token-file " << s["token_file"].get<std::string>()
            << ")\n"
            << "python (/usr/bin/python3, grpcio):\n"
            << "  import grpc, json\n"
            << "  s = json.load(open('" << state_file << "'))\n"
            << "  read = lambda key: open(s[key], 'rb').read()\n"
            << "  creds = grpc.composite_channel_credentials(\n"
            << "      grpc.ssl_channel_credentials(read('tls_ca'), read('tls_client_key'), read('tls_client_cert')),\n"
            << "      grpc.access_token_call_credentials(read('token_file').decode().strip()))\n"
            << "  channel = grpc.secure_channel(s['orchestrator'], creds)\n";
}

Status RunUpCommand(const client::StackFlags& a) {
  // Block the stop signals before any thread exists, so sigwait gets them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  GRACE_ASSIGN_OR_RETURN(auto stack, client::BringUp(a, nullptr));
  std::cout << "GRACE stack is up:\n" << stack->Describe();
  const std::string state = fs::absolute(a.dir).string() + "/stack.json";
  // Written in the foreground too: clients read the addresses and the TLS
  // credentials from it (--stack), and `grace down` works either way.
  GRACE_RETURN_IF_ERROR(stack->WriteStateFile(state));
  PrintHowToCall(*stack, state);
  if (a.detach) {
    stack->Release();
    std::cout << "detached; state in " << state << "; stop with: grace down --dir " << a.dir << "\n";
    std::cout.flush();
    return Status::Ok();
  }
  std::cout << "Ctrl-C (or SIGTERM) stops the services\n";
  std::cout.flush();
  int sig = 0;
  sigwait(&set, &sig);
  std::cerr << "stopping (orchestrator first, in-flight calls finish)\n";
  stack->Stop();
  std::error_code ec;
  fs::remove(state, ec);
  std::cerr << "stopped\n";
  return Status::Ok();
}

Status RunDownCommand(const std::string& dir) {
  const std::string state = fs::absolute(dir).string() + "/stack.json";
  GRACE_ASSIGN_OR_RETURN(auto stack, client::Stack::FromStateFile(state));
  stack->Stop();
  std::error_code ec;
  fs::remove(state, ec);
  std::cout << "stopped the stack of " << state << "\n";
  return Status::Ok();
}

void RegisterUpDown(CLI::App& root) {
  auto a = std::make_shared<client::StackFlags>();
  CLI::App* up = root.add_subcommand(
      "up",
      "Start gate, llm, autoencoder and orchestrator on loopback (training missing artifacts first); --tls: mutual "
      "TLS on every hop and client tokens, credentials listed in DIR/stack.json");
  client::AddStackFlags(up, *a);
  up->add_flag("--detach", a->detach, "Write DIR/stack.json and return, leaving the services running");
  up->callback([a] { client::RunReportingFailure([&] { return RunUpCommand(*a); }); });

  auto dir = std::make_shared<std::string>("grace-stack");
  CLI::App* down = root.add_subcommand("down", "Stop a stack started with `grace up --detach`");
  down->add_option("--dir", *dir, "The --dir given to grace up")->capture_default_str();
  down->callback([dir] { client::RunReportingFailure([&] { return RunDownCommand(*dir); }); });
}

}  // namespace

static CommandGroup kGroup("up", RegisterUpDown);

}  // namespace grace::cli
