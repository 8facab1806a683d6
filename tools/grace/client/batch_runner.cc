#include "tools/grace/client/batch_runner.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>
#include <unordered_set>

#include "common/data/csv/csv.h"
#include "common/rpc/channel.h"
#include "common/security/digest.h"
#include "common/rpc/metrics.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tools/grace/client/records.h"
#include "tools/grace/progress.h"

namespace grace::client {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// Appends records to the output and keeps the summary; one lock for both so
// the summary always matches the file.
class RecordSink {
 public:
  RecordSink(std::FILE* out, BatchSummary* summary, cli::Progress* progress)
      : out_(out), summary_(summary), progress_(progress) {}

  void Write(const json& record) {
    // replace: a message quoting a non-UTF-8 input byte must not make dump
    // throw (it used to end the run with std::terminate).
    const std::string line = record.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
    std::lock_guard<std::mutex> lock(mu_);
    std::fwrite(line.data(), 1, line.size(), out_);
    // Flushed per record: a crash loses at most the record being written.
    std::fflush(out_);
    if (record["error"].is_null()) {
      ++summary_->scored;
      summary_->routes[record["route"].get<std::string>()]++;
      for (const auto& [action, score] : record["final"].items()) {
        const int64_t n = ++summary_->final_count[action];
        double& mean = summary_->mean_final[action];
        mean += (score.get<double>() - mean) / static_cast<double>(n);
      }
    } else {
      ++summary_->failed;
      summary_->errors[record["error"]["code"].get<std::string>()]++;
    }
    if (progress_) progress_->Add(1);
  }

  void CountRetry(int64_t n) {
    std::lock_guard<std::mutex> lock(mu_);
    summary_->retries += n;
  }

 private:
  std::mutex mu_;
  std::FILE* out_;
  BatchSummary* summary_;
  cli::Progress* progress_;
};

std::chrono::milliseconds Backoff(int attempt) {
  // 50 ms, 100, 200, ... capped at 2 s.
  return std::chrono::milliseconds(std::min(2000, 50 << std::min(attempt, 6)));
}

class Worker {
 public:
  Worker(std::shared_ptr<grpc::Channel> channel, const BatchOptions& options, RecordSink* sink)
      : stub_(grace::v1::OrchestratorService::NewStub(channel)), options_(options), sink_(sink) {}

  void Run(std::vector<const grace::v1::AssessRequest*> chunk) {
    for (int attempt = 1; !chunk.empty(); ++attempt) {
      const bool last = attempt >= options_.max_attempts;
      std::vector<const grace::v1::AssessRequest*> again;
      grpc::Status status;
      std::vector<grace::v1::AssessResponse> answers;
      Call(chunk, &status, &answers);
      if (!status.ok()) {
        if (!last && IsTransient(status.error_code())) {
          spdlog::debug("call failed ({}), retrying {} scenes: {}", rpc::GrpcCodeName(status.error_code()),
                        chunk.size(), status.error_message());
          sink_->CountRetry(static_cast<int64_t>(chunk.size()));
          std::this_thread::sleep_for(Backoff(attempt));
          continue;
        }
        for (const auto* r : chunk) {
          sink_->Write(ErrorRecord(r->scene().scene_id(), status.error_code(), status.error_message()));
        }
        return;
      }
      for (size_t i = 0; i < chunk.size(); ++i) {
        const auto& a = answers[i];
        const int code = a.has_error() ? a.error().code() : 0;
        if (code != 0 && !last && IsTransient(code)) {
          again.push_back(chunk[i]);
          continue;
        }
        json rec = ResponseToRecord(a);
        // The orchestrator echoes the id; keep the input's id if it did not.
        if (a.scene_id().empty()) rec["scene_id"] = chunk[i]->scene().scene_id();
        sink_->Write(rec);
      }
      if (!again.empty()) {
        sink_->CountRetry(static_cast<int64_t>(again.size()));
        std::this_thread::sleep_for(Backoff(attempt));
      }
      chunk = std::move(again);
    }
  }

 private:
  void Call(const std::vector<const grace::v1::AssessRequest*>& chunk, grpc::Status* status,
            std::vector<grace::v1::AssessResponse>* answers) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(options_.deadline_ms));
    if (options_.batch_size <= 1 && chunk.size() == 1) {
      grace::v1::AssessResponse resp;
      *status = stub_->Assess(&ctx, *chunk[0], &resp);
      if (status->ok()) answers->push_back(std::move(resp));
      return;
    }
    grace::v1::AssessBatchRequest req;
    for (const auto* r : chunk) *req.add_requests() = *r;
    grace::v1::AssessBatchResponse resp;
    *status = stub_->AssessBatch(&ctx, req, &resp);
    if (!status->ok()) return;
    if (resp.responses_size() != static_cast<int>(chunk.size())) {
      *status = grpc::Status(grpc::StatusCode::INTERNAL,
                             fmt::format("orchestrator answered {} of {} scenes", resp.responses_size(), chunk.size()));
      return;
    }
    answers->assign(resp.responses().begin(), resp.responses().end());
  }

  std::unique_ptr<grace::v1::OrchestratorService::Stub> stub_;
  const BatchOptions& options_;
  RecordSink* sink_;
};

}  // namespace

bool IsTransient(int code) {
  return code == grpc::StatusCode::UNAVAILABLE || code == grpc::StatusCode::RESOURCE_EXHAUSTED ||
         code == grpc::StatusCode::ABORTED || code == grpc::StatusCode::DEADLINE_EXCEEDED;
}

StatusOr<std::vector<std::string>> ResumeOutput(const std::string& path, const std::vector<std::string>& retry_ids) {
  std::vector<std::string> ids;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return ids;
  std::string content;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) return NotFound("cannot read output " + path);
    content.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  bool rewrite = false;
  if (!content.empty() && content.back() != '\n') {
    const auto keep = content.rfind('\n');
    const size_t size = keep == std::string::npos ? 0 : keep + 1;
    spdlog::warn("{}: cutting off a torn last record ({} bytes) from an interrupted run", path,
                 content.size() - size);
    std::filesystem::resize_file(path, size, ec);
    if (ec) return Internal("cannot truncate " + path + ": " + ec.message());
    content.resize(size);
  }
  // First pass: which scenes have a good record.
  struct Line {
    std::string_view text;
    std::string scene_id;
    bool record = false, good = false;
  };
  std::vector<Line> lines;
  std::unordered_set<std::string> good;
  size_t start = 0;
  int line_no = 0;
  while (start < content.size()) {
    const size_t end = content.find('\n', start);
    Line l;
    l.text = std::string_view(content.data() + start, end - start + 1);  // with its newline
    start = end + 1;
    ++line_no;
    const std::string_view body = l.text.substr(0, l.text.size() - 1);
    if (!body.empty()) {
      json j = json::parse(body, nullptr, false);
      if (j.is_discarded() || !j.is_object() || !j.contains("scene_id") || !j["scene_id"].is_string()) {
        spdlog::warn("{}:{}: not a batch record, ignored", path, line_no);
      } else {
        l.record = true;
        l.scene_id = j["scene_id"].get<std::string>();
        l.good = !j.contains("error") || j["error"].is_null();
        if (l.good) good.insert(l.scene_id);
      }
    }
    lines.push_back(std::move(l));
  }
  // Second pass: keep one good record per scene; drop the error records of
  // scenes asked again now or already answered.
  const std::unordered_set<std::string> retry(retry_ids.begin(), retry_ids.end());
  std::unordered_set<std::string> written;
  std::string kept;
  kept.reserve(content.size());
  int64_t dropped = 0;
  for (const Line& l : lines) {
    bool keep = true;
    if (l.record && l.good) {
      keep = written.insert(l.scene_id).second;
      if (keep) ids.push_back(l.scene_id);
    } else if (l.record) {
      keep = !good.count(l.scene_id) && !retry.count(l.scene_id);
    }
    if (keep) {
      kept.append(l.text);
    } else {
      ++dropped;
      rewrite = true;
    }
  }
  if (rewrite) {
    const std::string tmp = path + ".resume.tmp";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << kept;
      out.flush();
      if (!out) return Internal("cannot write " + tmp + " while compacting " + path);
    }
    std::filesystem::rename(tmp, path, ec);
    if (ec) return Internal("cannot replace " + path + ": " + ec.message());
    spdlog::info("{}: dropped {} records superseded by this run (failed scenes asked again, duplicates)", path,
                 dropped);
  }
  return ids;
}

Status CheckInputUnchanged(const std::string& in_path, const std::string& out_path, bool allow_changed) {
  GRACE_ASSIGN_OR_RETURN(const std::string content, data::ReadFileToString(in_path));
  const std::string digest = security::Sha256Hex(content);
  const std::string sidecar = out_path + ".input";
  std::error_code ec;
  const bool resuming = std::filesystem::exists(out_path, ec) && std::filesystem::file_size(out_path, ec) > 0;
  if (resuming && std::filesystem::exists(sidecar, ec)) {
    std::ifstream in(sidecar);
    json j = json::parse(in, nullptr, false);
    const std::string before = j.is_object() && j.contains("sha256") && j["sha256"].is_string() ? j["sha256"].get<std::string>() : "";
    if (before != digest && !allow_changed) {
      return FailedPrecondition("--in " + in_path + " changed since --out " + out_path +
                                " was started (sha256 " + before.substr(0, 12) + "... then, " + digest.substr(0, 12) +
                                "... now): its records would mix two inputs; use a new --out, or pass "
                                "--allow-changed-input to resume anyway");
    }
  }
  const std::string tmp = sidecar + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << json{{"input", in_path}, {"sha256", digest}, {"bytes", content.size()}}.dump() << "\n";
    if (!out) return Internal("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, sidecar, ec);
  if (ec) return Internal("cannot write " + sidecar + ": " + ec.message());
  return Status::Ok();
}

StatusOr<BatchSummary> RunBatch(const std::vector<grace::v1::AssessRequest>& requests, const BatchOptions& options,
                                const std::vector<RejectedScene>& rejected) {
  if (options.concurrency < 1) return InvalidArgument("--concurrency must be at least 1");
  if (options.batch_size < 1) return InvalidArgument("--batch-size must be at least 1");
  GRACE_RETURN_IF_ERROR(rpc::CheckChannelSecurity(options.security));
  auto channel = rpc::MakeChannel(options.orchestrator, "grace.v1.OrchestratorService", options.security);
  if (!channel.ok()) return channel.status().WithContext("--orchestrator");
  std::vector<std::string> input_ids;
  input_ids.reserve(requests.size() + rejected.size());
  for (const auto& r : requests) input_ids.push_back(r.scene().scene_id());
  for (const auto& r : rejected) input_ids.push_back(r.scene_id);
  GRACE_ASSIGN_OR_RETURN(const std::vector<std::string> done_ids, ResumeOutput(options.out_path, input_ids));
  const std::unordered_set<std::string> done(done_ids.begin(), done_ids.end());

  BatchSummary summary;
  summary.scenes_total = static_cast<int64_t>(requests.size() + rejected.size());
  std::vector<const grace::v1::AssessRequest*> todo;
  for (const auto& r : requests) {
    if (done.count(r.scene().scene_id())) {
      ++summary.skipped_done;
    } else {
      todo.push_back(&r);
    }
  }
  std::FILE* out = std::fopen(options.out_path.c_str(), "a");
  if (out == nullptr) return NotFound("cannot open output " + options.out_path + " for appending");
  if (summary.skipped_done > 0) {
    spdlog::info("resuming: {} of {} scenes already answered in {}", summary.skipped_done, summary.scenes_total,
                 options.out_path);
  }

  std::unique_ptr<cli::Progress> progress;
  if (options.progress) progress = std::make_unique<cli::Progress>("assess", static_cast<int64_t>(todo.size() + rejected.size()));
  RecordSink sink(out, &summary, progress.get());
  for (const auto& r : rejected) {
    if (done.count(r.scene_id)) {
      ++summary.skipped_done;
      continue;
    }
    sink.Write(ErrorRecord(r.scene_id, grpc::StatusCode::INVALID_ARGUMENT, r.message));
  }
  const size_t chunk_size = static_cast<size_t>(options.batch_size);
  std::atomic<size_t> next{0};
  const auto start = Clock::now();
  std::vector<std::thread> threads;
  const int workers = static_cast<int>(std::min<size_t>(options.concurrency, (todo.size() + chunk_size - 1) / chunk_size));
  for (int w = 0; w < workers; ++w) {
    threads.emplace_back([&] {
      Worker worker(*channel, options, &sink);
      for (;;) {
        const size_t begin = next.fetch_add(chunk_size);
        if (begin >= todo.size()) return;
        const size_t end = std::min(todo.size(), begin + chunk_size);
        worker.Run({todo.begin() + static_cast<std::ptrdiff_t>(begin), todo.begin() + static_cast<std::ptrdiff_t>(end)});
      }
    });
  }
  for (auto& t : threads) t.join();
  if (progress) progress->Finish();
  std::fclose(out);
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const int64_t answered = summary.scored + summary.failed;
  summary.scenes_per_second = summary.wall_seconds > 0 ? static_cast<double>(answered) / summary.wall_seconds : 0;
  return summary;
}

json BatchSummary::ToJson() const {
  json routes_json = json::object();
  for (const auto& [route, n] : routes) {
    routes_json[route] = {{"count", n}, {"share", scored ? static_cast<double>(n) / static_cast<double>(scored) : 0.0}};
  }
  return {{"scenes", scenes_total},   {"skipped_already_done", skipped_done},
          {"scored", scored},         {"failed", failed},
          {"retries", retries},       {"routes", routes_json},
          {"errors", errors},         {"mean_final_score", mean_final},
          {"wall_seconds", wall_seconds}, {"scenes_per_second", scenes_per_second}};
}

std::string BatchSummary::ToText() const {
  std::string out = fmt::format("scenes: {} in the input, {} already done, {} scored now, {} failed\n", scenes_total,
                                skipped_done, scored, failed);
  if (!routes.empty()) out += "routes:\n";
  for (const auto& [route, n] : routes) {
    out += fmt::format("  {:<28} {:>8}  {:5.1f}%\n", route, n,
                       scored ? 100.0 * static_cast<double>(n) / static_cast<double>(scored) : 0.0);
  }
  if (!mean_final.empty()) out += "mean final score per action:\n";
  for (const auto& [action, mean] : mean_final) {
    out += fmt::format("  {:<28} {:6.3f}  (n={})\n", action, mean, final_count.at(action));
  }
  if (!errors.empty()) {
    out += "errors:\n";
    for (const auto& [code, n] : errors) out += fmt::format("  {:<28} {:>8}\n", code, n);
  }
  if (retries > 0) out += fmt::format("retried after transient errors: {} scene attempts\n", retries);
  out += fmt::format("wall time {:.2f} s, throughput {:.0f} scenes/s\n", wall_seconds, scenes_per_second);
  return out;
}

}  // namespace grace::client
