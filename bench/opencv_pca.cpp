// cv::PCA on the same benchmark data (the comparison the issue asks for).
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>

#include "data.hpp"

namespace {
void BM_cvPCA(benchmark::State& st) {
  const int k = static_cast<int>(st.range(0)), m = static_cast<int>(st.range(1));
  RowMatrixF X = bench_patterns(k, m);
  cv::Mat data(k, m, CV_32F, X.data());
  for (auto _ : st) {
    cv::PCA pca(data, cv::Mat(), cv::PCA::DATA_AS_ROW, 8);
    benchmark::DoNotOptimize(pca.eigenvalues.data);
  }
}
BENCHMARK(BM_cvPCA)->Args({400, 27648})->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_cvPCA)->Args({2000, 76800})->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_cvPCA_project(benchmark::State& st) {
  RowMatrixF X = bench_patterns(400, 27648);
  cv::Mat data(400, 27648, CV_32F, X.data());
  cv::PCA pca(data, cv::Mat(), cv::PCA::DATA_AS_ROW, 8);
  cv::Mat row = data.row(7).clone(), out;
  for (auto _ : st) {
    pca.project(row, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_cvPCA_project)->Unit(benchmark::kMicrosecond);
}  // namespace

BENCHMARK_MAIN();
