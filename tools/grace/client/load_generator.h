// `grace bench assess`: a closed-loop load generator for the orchestrator.
// `concurrency` calls are in flight at all times (async gRPC on a completion
// queue); each completion immediately issues the next call. Reports
// throughput and latency percentiles per run and the median over runs.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"
#include "grace/v1/orchestrator.pb.h"

namespace grace::client {

struct LoadOptions {
  std::string target;           // orchestrator address
  rpc::ChannelSecurityOptions security{};  // TLS, client certificate, token (bench --tls)
  std::string mode = "unary";   // unary | batch | stream
  double duration_s = 5;        // measured part of each run
  double warmup_s = 1;          // before each run, not measured
  int concurrency = 16;         // calls (unary, batch) or streams (stream) in flight
  int batch_size = 100;         // scenes per AssessBatch call
  int stream_window = 16;       // requests in flight per stream
  int deadline_ms = 2000;
  int runs = 3;
  int connections = 2;          // channels (HTTP/2 connections) the calls spread over
  // Requests to send, cycled (a small pool keeps the LLM answers cached).
  std::vector<grace::v1::AssessRequest> pool;
};

struct RunResult {
  double seconds = 0;
  int64_t calls = 0;    // completed OK
  int64_t scenes = 0;   // scenes answered OK
  int64_t errors = 0;   // failed calls (or failed items in a batch)
  std::map<std::string, int64_t> error_codes;
  double calls_per_s = 0;
  double scenes_per_s = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0;  // per call (per message in stream mode)

  nlohmann::json ToJson() const;
};

struct LoadReport {
  LoadOptions options;
  std::vector<RunResult> runs;
  RunResult median;  // field-wise median over runs

  nlohmann::json ToJson() const;
  std::string ToText() const;
};

StatusOr<LoadReport> RunLoad(const LoadOptions& options);

// The median of each field over runs (errors: the sum).
RunResult MedianOf(const std::vector<RunResult>& runs);
// The median of v (0 when empty).
double Median(std::vector<double> v);

// The q-quantile of v (nearest rank; reorders v; 0 when empty).
double Percentile(std::vector<double>& v, double q);
// A channel with its own connection (index tells them apart).
std::shared_ptr<grpc::Channel> NewBenchChannel(const std::string& target, int index,
                                               const std::shared_ptr<grpc::ChannelCredentials>& credentials,
                                               const rpc::ChannelSecurityOptions& security);

}  // namespace grace::client
