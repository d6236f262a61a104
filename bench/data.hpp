// Benchmark data: k patterns of m pixels with a decaying spectrum plus noise (float32, row-major),
// deterministic for a seed; optionally dumped for the scikit-learn comparison.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

using RowMatrixF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

inline RowMatrixF bench_patterns(int k, int m, std::uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> nd;
  const int r = 20;
  RowMatrixF Z(k, r), V(r, m);
  for (int i = 0; i < Z.size(); ++i) Z.data()[i] = nd(rng) * 10.0f / (1 + i % r);
  for (int i = 0; i < V.size(); ++i) V.data()[i] = nd(rng) / std::sqrt(static_cast<float>(m));
  RowMatrixF X = Z * V;
  std::uniform_real_distribution<float> u(-0.05f, 0.05f);
  for (int i = 0; i < X.size(); ++i) X.data()[i] += 1.0f + u(rng);
  if (const char* dir = std::getenv("EIGENSKILL_BENCH_DUMP")) {  // raw float32, k × m row-major
    const std::string path = std::string(dir) + "/patterns_" + std::to_string(k) + "x" + std::to_string(m) + ".f32";
    if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
      std::fwrite(X.data(), sizeof(float), static_cast<std::size_t>(X.size()), f);
      std::fclose(f);
    }
  }
  return X;
}
