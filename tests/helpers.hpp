// Test helpers: expected errors, temp folders, matrices exchanged with the Python reference
// scripts, data.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/QR>
#include <cxxabi.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <source_location>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <typeinfo>
#include <utility>

#include "eigenskill/error.hpp"
#include "eigenskill/image.hpp"

namespace testing_helpers {

inline std::string source_dir() { return EIGENSKILL_SOURCE_DIR; }

// The readable name of a type ("eigenskill::OptionError").
inline std::string type_name(const std::type_info& t) {
  int status = 0;
  const std::unique_ptr<char, void (*)(void*)> name(abi::__cxa_demangle(t.name(), nullptr, nullptr, &status), std::free);
  return status == 0 && name ? name.get() : t.name();
}

// Runs fn, which must throw an E whose what() contains text. Records a failure at the caller's
// line when nothing is thrown, when another type is thrown (named with its what()), or when the
// message lacks text. Returns what(), or "" after a failure, so a caller can check more of it:
//   expect_error<OptionError>([&] { SkillModel::fit(d, o); }, "'dq' is not one of the outputs");
template <class E, class Fn>
std::string expect_error(Fn&& fn, std::string_view text = {}, std::source_location at = std::source_location::current()) {
  static_assert(std::is_base_of_v<std::exception, E>, "expect_error<E>: E is an exception type");
  const std::string want = type_name(typeid(E));
  try {
    std::forward<Fn>(fn)();
  } catch (const E& e) {
    const std::string what = e.what();
    if (what.find(text) != std::string::npos) return what;
    ADD_FAILURE_AT(at.file_name(), static_cast<int>(at.line()))
        << type_name(typeid(e)) << " thrown, but its message lacks \"" << text << "\":\n  " << what;
    return "";
  } catch (const std::exception& e) {
    ADD_FAILURE_AT(at.file_name(), static_cast<int>(at.line()))
        << "expected " << want << ", but " << type_name(typeid(e)) << " was thrown: " << e.what();
    return "";
  } catch (...) {
    ADD_FAILURE_AT(at.file_name(), static_cast<int>(at.line())) << "expected " << want << ", but something not a std::exception was thrown";
    return "";
  }
  ADD_FAILURE_AT(at.file_name(), static_cast<int>(at.line()))
      << "expected " << want << (text.empty() ? "" : " with \"") << text << (text.empty() ? "" : "\"") << ", but nothing was thrown";
  return "";
}

// A fresh, empty folder under the system temp dir, removed with everything in it when the
// TempDir goes (a failed ASSERT_* returns from the test and no longer leaves it behind).
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("eigenskill_test_" + name + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { remove(); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  TempDir(TempDir&& o) noexcept : path_(std::exchange(o.path_, {})) {}
  TempDir& operator=(TempDir&& o) noexcept {
    if (this != &o) {
      remove();
      path_ = std::exchange(o.path_, {});
    }
    return *this;
  }

  const std::filesystem::path& path() const noexcept { return path_; }
  operator const std::filesystem::path&() const noexcept { return path_; }
  std::filesystem::path operator/(const std::filesystem::path& p) const { return path_ / p; }
  std::string string() const { return path_.string(); }

 private:
  static std::atomic<unsigned>& counter() {
    static std::atomic<unsigned> n{0};
    return n;
  }
  void remove() noexcept {
    if (path_.empty()) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::filesystem::path path_;
};

// Raw matrix file: int64 rows, int64 cols, then rows×cols float64 in row-major order.
inline void write_matrix(const std::filesystem::path& path, const Eigen::MatrixXd& m) {
  std::ofstream out(path, std::ios::binary);
  const std::int64_t r = m.rows(), c = m.cols();
  out.write(reinterpret_cast<const char*>(&r), 8);
  out.write(reinterpret_cast<const char*>(&c), 8);
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = m;
  out.write(reinterpret_cast<const char*>(rm.data()), static_cast<std::streamsize>(rm.size() * 8));
}

inline Eigen::MatrixXd read_matrix(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::int64_t r = 0, c = 0;
  in.read(reinterpret_cast<char*>(&r), 8);
  in.read(reinterpret_cast<char*>(&c), 8);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm(r, c);
  in.read(reinterpret_cast<char*>(rm.data()), static_cast<std::streamsize>(rm.size() * 8));
  if (!in) ADD_FAILURE() << "cannot read matrix " << path;
  return rm;
}

// Runs a reference script with Debian's python3 (numpy, scipy, scikit-learn).
inline void run_python(const std::string& script, const std::string& args) {
  const std::string cmd = "/usr/bin/python3 " + source_dir() + "/tests/ref/" + script + " " + args;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

// k patterns of dimension m with a known, decaying spectrum plus a little isotropic noise.
inline Eigen::MatrixXd spectrum_data(int k, int m, std::uint64_t seed, double noise = 0.05) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd;
  const double s[] = {10, 8, 6.5, 5, 4, 3.2, 2.5, 2, 1.5, 1.2};
  const int r = std::min(10, m);
  Eigen::MatrixXd V(m, r), Z(k, r), N(k, m);
  for (int i = 0; i < V.size(); ++i) V.data()[i] = nd(rng);
  for (int i = 0; i < Z.size(); ++i) Z.data()[i] = nd(rng);
  for (int i = 0; i < N.size(); ++i) N.data()[i] = nd(rng);
  Eigen::MatrixXd Q = Eigen::MatrixXd(V.householderQr().householderQ()).leftCols(r);
  for (int j = 0; j < r; ++j) Z.col(j) *= s[j];
  Eigen::MatrixXd X = Z * Q.transpose() + noise * N;
  X.rowwise() += Eigen::RowVectorXd::LinSpaced(m, 1.0, 2.0);  // a non-zero mean
  return X;
}

// A gray test scene: an elongated bright blob and a smaller dark one beside it on a mild
// texture, shifted by (dx, dy) pixels and rotated by th about the image centre.
inline eigenskill::Image8 texture(int w, int h, double dx, double dy, double th) {
  eigenskill::Image8 img(w, h, 1);
  const double cx = w / 2.0, cy = h / 2.0, c = std::cos(th), s = std::sin(th);
  const double su = w / 5.0, sv = h / 9.0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double u0 = x - cx - dx, v0 = y - cy - dy;
      const double u = c * u0 + s * v0, v = -s * u0 + c * v0;
      const double val = 90 + 120 * std::exp(-0.5 * (u * u / (su * su) + v * v / (sv * sv))) -
                         60 * std::exp(-0.5 * ((u - su) * (u - su) + (v - 2 * sv) * (v - 2 * sv)) / (sv * sv)) +
                         6 * std::sin(0.3 * x) * std::cos(0.25 * y);
      img.at(x, y) = static_cast<std::uint8_t>(std::clamp(val, 1.0, 255.0));
    }
  return img;
}

}  // namespace testing_helpers
