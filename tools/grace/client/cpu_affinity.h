// Which CPUs a benchmark's processes may run on. On a machine where the load
// generator shares the cores with the services it measures, its own threads
// (and, with TLS, its encryption) take CPU the services would have on a real
// network, where robots bring their own. `grace bench assess --stack
// --service-cpus 0 --client-cpus 1` puts the services on one set and the
// generator on the other: the nearest a single small machine comes to a
// client on another host. Linux sched_setaffinity; no effect elsewhere.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace grace::client {

// "0", "0,2", "0-3", "0-1,3": sorted, each CPU once. Every CPU must be one
// this process may run on; the errors name `flag` and the value.
StatusOr<std::vector<int>> ParseCpuList(std::string_view text, std::string_view flag);

// Binds every thread of this process (those running now and, through
// inheritance, those created later) to `cpus`.
Status PinThisProcess(const std::vector<int>& cpus);

std::string CpuListText(const std::vector<int>& cpus);  // "0,2"

}  // namespace grace::client
