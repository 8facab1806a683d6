#include "common/rpc/channel.h"

#include <arpa/inet.h>

#include <sstream>
#include <vector>

namespace grace::rpc {
namespace {

std::vector<std::string> SplitCommas(std::string_view s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

bool IsIpv4(const std::string& host) {
  in_addr a;
  return inet_pton(AF_INET, host.c_str(), &a) == 1;
}

}  // namespace

StatusOr<std::string> ResolveTarget(std::string_view targets) {
  if (targets.empty()) return InvalidArgument("backend address is empty");
  const std::string t(targets);
  for (const char* scheme : {"dns:", "ipv4:", "ipv6:", "unix:", "unix-abstract:"}) {
    if (t.rfind(scheme, 0) == 0) return t;
  }
  std::vector<std::string> entries = SplitCommas(t);
  std::vector<std::string> ipv4;
  for (const std::string& e : entries) {
    const auto colon = e.rfind(':');
    if (e.empty() || colon == std::string::npos || colon == 0 || colon + 1 == e.size()) {
      return InvalidArgument("backend address '" + e + "' in '" + t + "' is not host:port");
    }
    std::string host = e.substr(0, colon);
    const std::string port = e.substr(colon + 1);
    if (port.find_first_not_of("0123456789") != std::string::npos) {
      return InvalidArgument("backend address '" + e + "' has a non-numeric port");
    }
    if (host == "localhost") host = "127.0.0.1";
    if (!IsIpv4(host)) {
      if (entries.size() == 1) return "dns:///" + e;
      return InvalidArgument("backend address list '" + t + "' mixes a host name ('" + host +
                             "'); give IPv4 addresses or one dns:/// name");
    }
    ipv4.push_back(host + ":" + port);
  }
  std::string out = "ipv4:";
  for (size_t i = 0; i < ipv4.size(); ++i) out += (i ? "," : "") + ipv4[i];
  return out;
}

StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(std::string_view targets, std::string_view service,
                                                     const ChannelSecurityOptions& security) {
  GRACE_ASSIGN_OR_RETURN(const std::string target, ResolveTarget(targets));
  GRACE_ASSIGN_OR_RETURN(const std::shared_ptr<grpc::ChannelCredentials> credentials, MakeChannelCredentials(security));
  // round_robin spreads calls over every address the resolver returns (all
  // pods of a headless Service); UNAVAILABLE (a replica going away) is
  // retried on another one. retryThrottling is the retry budget: every
  // failure takes a token, every success gives back 0.1, and retries stop
  // while fewer than 5 of 10 are left, so when a backend is down for good
  // each call costs one attempt instead of five (README, Reliability).
  std::ostringstream config;
  config << R"({"loadBalancingConfig":[{"round_robin":{}}],"retryThrottling":{"maxTokens":10,"tokenRatio":0.1},)"
         << R"("methodConfig":[{"name":[{"service":")" << service
         << R"("}],"retryPolicy":{"maxAttempts":5,"initialBackoff":"0.02s","maxBackoff":"0.5s",)"
         << R"("backoffMultiplier":2,"retryableStatusCodes":["UNAVAILABLE"]}}]})";
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(config.str());
  args.SetInt(GRPC_ARG_ENABLE_RETRIES, 1);
  args.SetMaxReceiveMessageSize(64 * 1024 * 1024);
  // Re-resolve DNS often so new pods join quickly.
  args.SetInt(GRPC_ARG_DNS_MIN_TIME_BETWEEN_RESOLUTIONS_MS, 5000);
  AddChannelSecurityArgs(security, &args);
  return grpc::CreateCustomChannel(target, credentials, args);
}

}  // namespace grace::rpc
