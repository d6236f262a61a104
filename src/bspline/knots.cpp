// Knot vectors and the Cox–de Boor recursion (de Boor 1972; Piegl & Tiller, The NURBS Book, A2.2/A2.3).
#include <algorithm>
#include <cmath>

#include "eigenskill/bspline.hpp"

namespace eigenskill {

KnotVector::KnotVector(int order, std::vector<double> knots) : order_(order), knots_(std::move(knots)) {
  if (order < 1 || order > kMaxOrder)
    throw OptionError("KnotVector", "order " + std::to_string(order) + " must be in 1.." + std::to_string(kMaxOrder));
  const int n = static_cast<int>(knots_.size());
  if (n < 2 * order)
    throw OptionError("KnotVector", "order " + std::to_string(order) + " needs at least " +
                                std::to_string(2 * order) + " knots, got " + std::to_string(n));
  for (double t : knots_)
    if (!std::isfinite(t)) throw OptionError("KnotVector", "a knot is NaN or Inf");
  for (int i = 1; i < n; ++i)
    if (knots_[static_cast<std::size_t>(i)] < knots_[static_cast<std::size_t>(i - 1)])
      throw OptionError("KnotVector", "knot " + std::to_string(i) + " (" + std::to_string(knots_[i]) +
                                  ") is smaller than the one before; knots must not decrease");
  if (!(knots_.front() < knots_.back())) throw OptionError("KnotVector", "the range [a, b] is empty");
  for (int i = 0; i < order; ++i)
    if (knots_[static_cast<std::size_t>(i)] != knots_.front() || knots_[static_cast<std::size_t>(n - 1 - i)] != knots_.back())
      throw OptionError("KnotVector", "not clamped (the first and last " + std::to_string(order) +
                                  " knots must equal a and b)");
  for (int i = order; i < n - order; ++i) {
    int mult = 1;
    while (i + mult < n - order && knots_[static_cast<std::size_t>(i + mult)] == knots_[static_cast<std::size_t>(i)]) ++mult;
    if (mult > order || knots_[static_cast<std::size_t>(i)] <= knots_.front() || knots_[static_cast<std::size_t>(i)] >= knots_.back())
      throw OptionError("KnotVector", "interior knot " + std::to_string(knots_[static_cast<std::size_t>(i)]) +
                                  " must lie strictly inside (a, b) with multiplicity <= order");
  }
}

KnotVector KnotVector::with_interior(int order, double a, double b, std::vector<double> interior) {
  std::vector<double> t(static_cast<std::size_t>(std::max(order, 0)), a);
  t.insert(t.end(), interior.begin(), interior.end());
  t.insert(t.end(), static_cast<std::size_t>(std::max(order, 0)), b);
  return KnotVector(order, std::move(t));
}

KnotVector KnotVector::uniform(int order, int count, double a, double b) {
  if (count < order)
    throw OptionError("KnotVector", "" + std::to_string(count) + " basis functions of order " +
                                std::to_string(order) + " are too few (need >= order)");
  const int nint = count - order;
  std::vector<double> in;
  for (int i = 1; i <= nint; ++i) in.push_back(a + (b - a) * i / (nint + 1));
  return with_interior(order, a, b, std::move(in));
}

KnotVector KnotVector::quantiles(int order, int count, std::span<const double> data, double a, double b) {
  if (count < order) return uniform(order, count, a, b);
  std::vector<double> s(data.begin(), data.end());
  std::sort(s.begin(), s.end());
  const int nint = count - order;
  std::vector<double> in;
  const double gap = 1e-6 * (b - a);
  for (int i = 1; i <= nint && !s.empty(); ++i) {
    const double q = static_cast<double>(i) / (nint + 1) * (static_cast<double>(s.size()) - 1);
    const auto lo = static_cast<std::size_t>(q);
    const double v = s[lo] + (q - lo) * (s[std::min(lo + 1, s.size() - 1)] - s[lo]);
    const double prev = in.empty() ? a : in.back();
    in.push_back(std::clamp(v, prev + gap, b - gap * (nint + 1 - i)));
  }
  if (static_cast<int>(in.size()) != nint) return uniform(order, count, a, b);
  return with_interior(order, a, b, std::move(in));
}

double KnotVector::greville(int i) const {
  if (order_ == 1) return 0.5 * (knots_[static_cast<std::size_t>(i)] + knots_[static_cast<std::size_t>(i + 1)]);
  double s = 0;
  for (int t = 1; t < order_; ++t) s += knots_[static_cast<std::size_t>(i + t)];
  return s / (order_ - 1);
}

std::vector<double> KnotVector::interior() const {
  return {knots_.begin() + order_, knots_.end() - order_};
}

int KnotVector::span(double x) const noexcept {
  const int n = count();
  if (!(x > knots_[static_cast<std::size_t>(order_ - 1)])) return order_ - 1;  // also NaN
  if (x >= knots_[static_cast<std::size_t>(n)]) return n - 1;
  // the last μ with t_μ <= x
  const auto it = std::upper_bound(knots_.begin() + order_, knots_.begin() + n, x);
  return static_cast<int>(it - knots_.begin()) - 1;
}

namespace {
// The non-zero B-splines of degree p on span μ at x (The NURBS Book, A2.2) into N[0..p].
void cox_de_boor(const std::vector<double>& t, int mu, int p, double x, double* N) {
  double left[kMaxOrder], right[kMaxOrder];
  N[0] = 1.0;
  for (int j = 1; j <= p; ++j) {
    left[j] = x - t[static_cast<std::size_t>(mu + 1 - j)];
    right[j] = t[static_cast<std::size_t>(mu + j)] - x;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      const double tmp = N[r] / (right[r + 1] + left[j - r]);
      N[r] = saved + right[r + 1] * tmp;
      saved = left[j - r] * tmp;
    }
    N[j] = saved;
  }
}
}  // namespace

int KnotVector::basis(double x, double* N) const noexcept {
  const double xc = std::clamp(x, lower(), upper());
  const int mu = span(xc), p = order_ - 1;
  cox_de_boor(knots_, mu, p, xc, N);
  return mu - p;
}

int KnotVector::basis(double x, double* N, double* dN) const noexcept {
  const int first = basis(x, N);
  const int p = order_ - 1;
  if (p == 0) {
    dN[0] = 0;
    return first;
  }
  // N'_{j,p} = p [N_{j,p−1}/(t_{j+p}−t_j) − N_{j+1,p−1}/(t_{j+p+1}−t_{j+1})], lower degree on the same span.
  double low[kMaxOrder];
  const double xc = std::clamp(x, lower(), upper());
  cox_de_boor(knots_, span(xc), p - 1, xc, low);
  for (int r = 0; r <= p; ++r) {
    const int j = first + r;
    double d = 0;
    if (r >= 1) {
      const double den = knots_[static_cast<std::size_t>(j + p)] - knots_[static_cast<std::size_t>(j)];
      if (den > 0) d += low[r - 1] / den;
    }
    if (r <= p - 1) {
      const double den = knots_[static_cast<std::size_t>(j + p + 1)] - knots_[static_cast<std::size_t>(j + 1)];
      if (den > 0) d -= low[r] / den;
    }
    dN[r] = p * d;
  }
  return first;
}

std::vector<double> KnotVector::basis_all(double x) const {
  std::vector<double> all(static_cast<std::size_t>(count()), 0.0);
  double v[kMaxOrder];
  const int first = basis(x, v);
  for (int r = 0; r < order_; ++r) all[static_cast<std::size_t>(first + r)] = v[r];
  return all;
}

}  // namespace eigenskill
