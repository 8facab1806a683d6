// A served model that SIGHUP can replace while calls keep using the one they
// started with: calls take a shared_ptr snapshot, a reload loads the new
// artifact from the same path off to the side and swaps it in atomically. A
// failed reload keeps the old model, logs why and counts
// grace_model_reload_total{service,result="error"}.
#pragma once

#include <chrono>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include <malloc.h>

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <spdlog/spdlog.h>

#include "common/core/status.h"
#include "common/rpc/metrics.h"

namespace grace::rpc {

template <typename Model>
class Reloadable {
 public:
  struct Loaded {
    std::shared_ptr<const Model> model;
    int64_t loaded_at_unix_ms = 0;
  };
  using Loader = std::function<StatusOr<std::unique_ptr<Model>>(const std::string& path)>;
  // id names a model in logs and in grace_model_info.
  using IdOf = std::function<std::string(const Model&)>;

  Reloadable(std::string path, Loader loader, IdOf id_of, Metrics* metrics)
      : path_(std::move(path)), loader_(std::move(loader)), id_of_(std::move(id_of)), metrics_(metrics) {
    if (metrics_ != nullptr) {
      auto& family = prometheus::BuildCounter()
                         .Name("grace_model_reload_total")
                         .Help("Model loads at start and on SIGHUP, by result (ok, error)")
                         .Register(*metrics_->registry());
      ok_ = &family.Add({{"service", metrics_->service()}, {"result", "ok"}});
      error_ = &family.Add({{"service", metrics_->service()}, {"result", "error"}});
    }
  }

  const std::string& path() const { return path_; }

  // Loads the artifact at path() and swaps it in; on error the current model
  // (if any) stays.
  Status Load() {
    std::lock_guard<std::mutex> reload_lock(reload_mu_);  // one reload at a time
    // Parsing an artifact (a JSON document of ~400 KB for the autoencoder)
    // peaks at several times its size; glibc keeps those freed pages, so
    // without a trim every SIGHUP left a serving process ~1 MB larger (the
    // soak test's RSS check saw it). Runs after the load, good or bad.
    struct TrimAfterLoad {
      ~TrimAfterLoad() { malloc_trim(0); }
    } trim_after_load;
    // A loader must return a Status; this backstop keeps any exception it
    // lets through (a parser's type_error, bad_alloc) from killing a serving
    // process on SIGHUP.
    StatusOr<std::unique_ptr<Model>> model = [&]() -> StatusOr<std::unique_ptr<Model>> {
      try {
        return loader_(path_);
      } catch (const std::exception& e) {
        return DataLoss(std::string("loading failed with an exception: ") + e.what());
      }
    }();
    if (!model.ok()) {
      if (error_ != nullptr) error_->Increment();
      const Status s = model.status().WithContext("loading --model " + path_);
      if (current()) spdlog::error("reload failed, keeping model {}: {}", current_id(), s.message());
      return s;
    }
    auto loaded = std::make_shared<Loaded>();
    loaded->model = std::shared_ptr<const Model>(std::move(*model));
    loaded->loaded_at_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                    std::chrono::system_clock::now().time_since_epoch())
                                    .count();
    const std::string id = id_of_(*loaded->model);
    std::string previous;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (current_) previous = id_of_(*current_->model);
      current_ = std::move(loaded);
    }
    if (ok_ != nullptr) ok_->Increment();
    if (metrics_ != nullptr) metrics_->SetModelInfo(id);
    if (previous.empty()) {
      spdlog::info("loaded model {} from {}", id, path_);
    } else {
      spdlog::info("reloaded model from {}: {} -> {}", path_, previous, id);
    }
    return Status::Ok();
  }

  // The model to use for one call (null before the first successful Load).
  std::shared_ptr<const Loaded> current() const {
    std::lock_guard<std::mutex> lock(mu_);
    return current_;
  }

 private:
  std::string current_id() const {
    auto c = current();
    return c ? id_of_(*c->model) : std::string();
  }

  std::string path_;
  Loader loader_;
  IdOf id_of_;
  Metrics* metrics_;
  prometheus::Counter* ok_ = nullptr;
  prometheus::Counter* error_ = nullptr;
  mutable std::mutex mu_;
  std::mutex reload_mu_;
  std::shared_ptr<const Loaded> current_;
};

}  // namespace grace::rpc
