// `grace up` / `grace down`: the four services on loopback (training the
// artifacts that are missing first), in the foreground or detached.
#include <signal.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/stack_flags.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

namespace fs = std::filesystem;

Status RunUpCommand(const client::StackFlags& a) {
  // Block the stop signals before any thread exists, so sigwait gets them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  GRACE_ASSIGN_OR_RETURN(auto stack, client::BringUp(a, nullptr));
  std::cout << "GRACE stack is up:\n" << stack->Describe();
  std::cout << "try:  grace assess --orchestrator " << stack->orchestrator().address()
            << " --features ...   |   grace batch --orchestrator " << stack->orchestrator().address()
            << " --in FILE --out out.jsonl\n";
  const std::string state = fs::absolute(a.dir).string() + "/stack.json";
  if (a.detach) {
    GRACE_RETURN_IF_ERROR(stack->WriteStateFile(state));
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
      "up", "Start gate, llm, autoencoder and orchestrator on loopback (training missing artifacts first)");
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
