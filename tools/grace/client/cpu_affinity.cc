#include "tools/grace/client/cpu_affinity.h"

#include <sched.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace grace::client {
namespace {

StatusOr<int> ParseCpu(std::string_view part, std::string_view text, std::string_view flag) {
  int cpu = -1;
  const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), cpu);
  if (ec != std::errc() || end != part.data() + part.size() || cpu < 0 || cpu >= CPU_SETSIZE) {
    return InvalidArgument(fmt::format("{} '{}': '{}' is not a CPU number (0-{})", flag, text, part, CPU_SETSIZE - 1));
  }
  return cpu;
}

}  // namespace

StatusOr<std::vector<int>> ParseCpuList(std::string_view text, std::string_view flag) {
  if (text.empty() || text.size() > 256) {
    return InvalidArgument(fmt::format("{}: give CPUs as e.g. 0, 0,2 or 0-3 (1-256 characters, got {})", flag, text.size()));
  }
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) {
    return Internal(fmt::format("{}: cannot read this process's CPUs: {}", flag, std::strerror(errno)));
  }
  std::vector<int> cpus;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view part = text.substr(start, comma - start);
    const size_t dash = part.find('-');
    GRACE_ASSIGN_OR_RETURN(const int first, ParseCpu(part.substr(0, dash), text, flag));
    int last = first;
    if (dash != std::string_view::npos) {
      GRACE_ASSIGN_OR_RETURN(last, ParseCpu(part.substr(dash + 1), text, flag));
      if (last < first) return InvalidArgument(fmt::format("{} '{}': range '{}' runs backwards", flag, text, part));
    }
    for (int cpu = first; cpu <= last; ++cpu) {
      if (!CPU_ISSET(cpu, &allowed)) {
        return InvalidArgument(fmt::format("{} '{}': CPU {} is not one this process may use (it may use {} CPUs)",
                                           flag, text, cpu, CPU_COUNT(&allowed)));
      }
      cpus.push_back(cpu);
    }
    start = comma + 1;
  }
  std::sort(cpus.begin(), cpus.end());
  cpus.erase(std::unique(cpus.begin(), cpus.end()), cpus.end());
  return cpus;
}

Status PinThisProcess(const std::vector<int>& cpus) {
  if (cpus.empty()) return Status::Ok();
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int cpu : cpus) CPU_SET(cpu, &set);
  // sched_setaffinity binds one thread; the threads gRPC has already started
  // are each named in /proc/self/task.
  std::error_code ec;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    const pid_t tid = static_cast<pid_t>(std::stol(task.path().filename().string()));
    if (sched_setaffinity(tid, sizeof set, &set) != 0 && errno != ESRCH) {
      return Internal(fmt::format("binding thread {} to CPUs {}: {}", tid, CpuListText(cpus), std::strerror(errno)));
    }
  }
  if (ec) return Internal("listing /proc/self/task: " + ec.message());
  return Status::Ok();
}

std::string CpuListText(const std::vector<int>& cpus) { return fmt::format("{}", fmt::join(cpus, ",")); }

}  // namespace grace::client
