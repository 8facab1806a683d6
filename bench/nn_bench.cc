// The GRACE autoencoder (MANNERS-DB+ shape: 9 slots, 7 categories) in C++
// and in PyTorch CPU with the same weights, in one run:
//   build-*/bench/grace_bench_nn [--torch-threads N] [--benchmark_repetitions=7 ...]
// C++: GraceModel::Correct at batch 1 and 256; one training epoch (4096
// samples, batch 32, Adam). PyTorch: bench/torch_bench.py on the same
// artifact, run as a subprocess; its medians appear as manual-time entries
// "torch/...", followed by a ratio table (medians of repeated runs).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include "common/ml/nn/grace_model.h"
#include "common/ml/nn/autoencoder.h"
#include "common/ml/nn/layers.h"
#include "common/ml/nn/trainer.h"

namespace {

using grace::ml::GraceModel;
using grace::ml::nn::Matrix;

constexpr int kSlots = 9;
constexpr int kTrainSamples = 4096;
constexpr int kRepeats = 7;

std::unique_ptr<GraceModel> MakeModel() {
  grace::ml::nn::AeConfig c;
  c.slots = kSlots;
  grace::ml::nn::Autoencoder ae(c);
  grace::ml::nn::Rng rng(1);
  ae.InitTorchDefault(rng);
  return GraceModel::FromTrained(grace::core::DatasetKind::kMannersDbPlus, std::move(ae),
                                 {{"model_id", "bench-grace"}, {"variant", "grace"}});
}

const GraceModel& Model() {
  static const std::unique_ptr<GraceModel> m = MakeModel();
  return *m;
}

struct Inputs {
  Matrix scores, labels;
};
Inputs MakeInputs(int batch) {
  grace::ml::nn::Rng rng(2);
  Inputs in{Matrix(batch, kSlots), Matrix(batch, 7)};
  for (Eigen::Index i = 0; i < in.scores.size(); ++i) in.scores.data()[i] = 3.0f + 2.0f * grace::ml::nn::UniformFloat(rng, 1.0f);
  for (Eigen::Index i = 0; i < in.labels.size(); ++i) in.labels.data()[i] = 0.5f + grace::ml::nn::UniformFloat(rng, 0.5f);
  return in;
}

grace::ml::nn::AeSamples TrainSamples() {
  grace::ml::nn::Rng rng(3);
  auto r = [&](int rows) {
    Matrix m(rows, kTrainSamples);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = 0.5f + grace::ml::nn::UniformFloat(rng, 0.5f);
    return m;
  };
  grace::ml::nn::AeSamples s;
  s.cond = Matrix(1, kTrainSamples);
  for (int i = 0; i < kTrainSamples; ++i) s.cond(0, i) = static_cast<float>(i % 2);
  s.s_in = r(kSlots);
  s.e_in = r(7);
  s.s_target = r(kSlots);
  s.e_target = r(7);
  return s;
}

// One training epoch: shuffled batches of 32, Adam step each.
void TrainEpoch(grace::ml::nn::Autoencoder& ae, const grace::ml::nn::AeSamples& s, grace::ml::nn::Adam& adam,
                grace::ml::nn::Rng& rng, std::vector<int>& order) {
  grace::ml::nn::Shuffle(order, rng);
  for (size_t start = 0; start < order.size(); start += 32) {
    const size_t len = std::min<size_t>(32, order.size() - start);
    ae.TrainStep(s, std::span<const int>(order.data() + start, len), rng, adam);
  }
}

void BM_CppInfer(benchmark::State& state) {
  const Inputs in = MakeInputs(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto out = Model().Correct(in.scores, in.labels);
    benchmark::DoNotOptimize(out.scores.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_CppInfer)->Name("cpp/infer")->Arg(1)->Arg(256);

// The dense kernels side by side (issue 14, point 4): the GEMM that
// training uses (Dense::Forward, Eigen; rounds a column by its place in the
// batch) and the position-independent per-column product inference uses
// (Dense::Infer). Args: batch, in, out (the encoder's first layer 129 ->
// 256 and the score head 256 -> 9).
template <bool kPerColumn>
void BM_Dense(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0)), in = static_cast<int>(state.range(1)),
            out = static_cast<int>(state.range(2));
  grace::ml::nn::Rng rng(5);
  grace::ml::nn::Dense d(in, out);
  d.InitTorchDefault(rng);
  Matrix x(in, batch), y;
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = grace::ml::nn::UniformFloat(rng, 1.0f);
  for (auto _ : state) {
    if (kPerColumn) {
      d.Infer(x, y);
    } else {
      d.Forward(x, y);
    }
    benchmark::DoNotOptimize(y.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_Dense<false>)->Name("cpp/dense_gemm")->Args({1, 129, 256})->Args({256, 129, 256})->Args({256, 256, 9});
BENCHMARK(BM_Dense<true>)->Name("cpp/dense_per_column")->Args({1, 129, 256})->Args({256, 129, 256})->Args({256, 256, 9});

void BM_CppTrainEpoch(benchmark::State& state) {
  const auto samples = TrainSamples();
  grace::ml::nn::Autoencoder ae = Model().network();
  auto params = ae.Params();
  grace::ml::nn::Adam adam(params, {});
  grace::ml::nn::Rng rng(4);
  std::vector<int> order(kTrainSamples);
  std::iota(order.begin(), order.end(), 0);
  for (auto _ : state) TrainEpoch(ae, samples, adam, rng, order);
  state.SetItemsProcessed(state.iterations() * kTrainSamples);
}
BENCHMARK(BM_CppTrainEpoch)->Name("cpp/train_epoch_4096")->Unit(benchmark::kMillisecond);

// Median over kRepeats of the mean time of enough iterations for ~0.2 s.
template <typename F>
double MedianSeconds(F fn) {
  fn();
  std::vector<double> t;
  for (int r = 0; r < kRepeats; ++r) {
    int n = 1;
    for (;;) {
      const auto a = std::chrono::steady_clock::now();
      for (int i = 0; i < n; ++i) fn();
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
      if (s >= 0.2) {
        t.push_back(s / n);
        break;
      }
      n *= 2;
    }
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int torch_threads = 1;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--torch-threads=", 0) == 0) {
      torch_threads = std::atoi(a.c_str() + 16);
    } else {
      args.push_back(argv[i]);
    }
  }
  int bargc = static_cast<int>(args.size());
  // Same weights on both sides: the artifact the C++ side uses.
  const std::string path =
      (std::filesystem::temp_directory_path() / ("grace_bench_nn_" + std::to_string(::getpid()) + ".json")).string();
  if (!Model().Save(path).ok()) {
    std::cerr << "cannot write " << path << "\n";
    return 1;
  }
  const std::string cmd = std::string("/usr/bin/python3 ") + GRACE_TORCH_BENCH_SCRIPT + " --model " + path +
                          " --threads " + std::to_string(torch_threads) + " --train-samples " +
                          std::to_string(kTrainSamples) + " --repeats " + std::to_string(kRepeats);
  std::cerr << "running PyTorch side: " << cmd << "\n";
  nlohmann::json torch;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    std::string text;
    char buf[4096];
    while (size_t n = std::fread(buf, 1, sizeof buf, p)) text.append(buf, n);
    const int rc = ::pclose(p);
    try {
      torch = nlohmann::json::parse(text);
    } catch (const std::exception& e) {
      std::cerr << "PyTorch side failed (rc " << rc << "): " << e.what() << "\n" << text << "\n";
    }
  }
  std::filesystem::remove(path);
  if (!torch.is_null()) {
    // Same weights: compare one output.
    Matrix x(1, kSlots);
    for (int s = 0; s < kSlots; ++s) x(0, s) = 1.0f + 4.0f * static_cast<float>(s) / (kSlots - 1);
    const auto out = Model().Correct(x, Matrix::Constant(1, 7, 0.5f));
    double max_diff = 0;
    for (int s = 0; s < kSlots; ++s)
      max_diff = std::max(max_diff, std::abs((out.scores(0, s) - 1.0) / 4.0 - torch["check"]["scores"][s].get<double>()));
    std::cerr << "same-weights check: max |C++ - torch| of S' = " << max_diff << "\n";
    for (const char* b : {"1", "256"}) {
      const double t = torch["infer"][b].get<double>();
      benchmark::RegisterBenchmark((std::string("torch/infer/") + b).c_str(),
                                   [t](benchmark::State& st) {
                                     for (auto _ : st) st.SetIterationTime(t);
                                   })
          ->UseManualTime()
          ->Iterations(1);
    }
    const double te = torch["train_epoch"].get<double>();
    benchmark::RegisterBenchmark("torch/train_epoch_4096",
                                 [te](benchmark::State& st) {
                                   for (auto _ : st) st.SetIterationTime(te);
                                 })
        ->UseManualTime()
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&bargc, args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (torch.is_null()) return 1;

  // Ratio table from medians measured the same way on both sides.
  const Inputs in1 = MakeInputs(1), in256 = MakeInputs(256);
  const double c1 = MedianSeconds([&] { benchmark::DoNotOptimize(Model().Correct(in1.scores, in1.labels).scores.data()); });
  const double c256 =
      MedianSeconds([&] { benchmark::DoNotOptimize(Model().Correct(in256.scores, in256.labels).scores.data()); });
  const auto samples = TrainSamples();
  std::vector<double> train_times;
  for (int r = 0; r < kRepeats; ++r) {
    grace::ml::nn::Autoencoder ae = Model().network();
    auto params = ae.Params();
    grace::ml::nn::Adam adam(params, {});
    grace::ml::nn::Rng rng(5 + r);
    std::vector<int> order(kTrainSamples);
    std::iota(order.begin(), order.end(), 0);
    const auto a = std::chrono::steady_clock::now();
    TrainEpoch(ae, samples, adam, rng, order);
    train_times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(train_times.begin(), train_times.end());
  const double ct = train_times[train_times.size() / 2];
  const double t1 = torch["infer"]["1"], t256 = torch["infer"]["256"], tt = torch["train_epoch"];
  std::printf("\nMedians of %d repeats (torch %s, %d thread(s); C++ Eigen float32, 1 thread)\n", kRepeats,
              torch["torch"].get<std::string>().c_str(), torch["threads"].get<int>());
  std::printf("%-26s %14s %14s %10s %8s\n", "", "C++", "PyTorch", "ratio", "target");
  std::printf("%-26s %11.2f us %11.2f us %9.1fx %7s\n", "inference, batch 1", c1 * 1e6, t1 * 1e6, t1 / c1, ">=10x");
  std::printf("%-26s %11.2f us %11.2f us %9.1fx %7s\n", "inference, batch 256", c256 * 1e6, t256 * 1e6, t256 / c256, ">=2x");
  std::printf("%-26s %11.2f ms %11.2f ms %9.1fx %7s\n", "training epoch (4096, b32)", ct * 1e3, tt * 1e3, tt / ct, ">=5x");
  return 0;
}
