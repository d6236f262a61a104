// The tensor-product B-spline fuzzy controller: evaluation of the firing rules (§2.3, §4.3).
#include <cmath>
#include <limits>
#include <sstream>

#include "eigenskill/bspline.hpp"

namespace eigenskill {

std::size_t BsplineController::bytes_needed(const std::vector<int>& counts, int outputs) {
  double rules = 1;
  for (int c : counts) rules *= c;
  const double bytes = rules * outputs * sizeof(double);
  return bytes > static_cast<double>(std::numeric_limits<std::size_t>::max() / 2)
             ? std::numeric_limits<std::size_t>::max() / 2
             : static_cast<std::size_t>(bytes);
}

Eigen::Index BsplineController::layout(int outputs, std::size_t cap) {
  const int n = static_cast<int>(knots_.size());
  if (n < 1 || n > kMaxInputs)
    throw OptionError("BsplineController.knots", std::to_string(n) + " inputs; need 1.." + std::to_string(kMaxInputs));
  if (outputs < 1) throw OptionError("BsplineController.outputs", "need at least one output");
  std::vector<int> counts;
  for (const auto& k : knots_) {
    if (k.order() < 1) throw OptionError("BsplineController.knots", "an input has no knot vector");
    counts.push_back(k.count());
  }
  const std::size_t need = bytes_needed(counts, outputs);
  if (need > cap)
    throw OptionError("SkillOptions.basis", "the grid " + grid_text(knots_) + " with " + std::to_string(outputs) + " outputs needs " +
                                                std::to_string(need >> 20) + " MiB of control vertices, over the cap of " +
                                                std::to_string(cap >> 20) + " MiB; use fewer basis functions or components");
  Eigen::Index stride = 1;
  for (int j = n - 1; j >= 0; --j) {
    strides_[static_cast<std::size_t>(j)] = stride;
    stride *= counts[static_cast<std::size_t>(j)];
  }
  return stride;
}

BsplineController::BsplineController(std::vector<KnotVector> knots, int outputs, std::size_t cap)
    : knots_(std::move(knots)) {
  vertices_.setZero(layout(outputs, cap), outputs);
}

BsplineController::BsplineController(std::vector<KnotVector> knots, Eigen::MatrixXd vertices) : knots_(std::move(knots)) {
  const Eigen::Index rules = layout(static_cast<int>(vertices.cols()), std::numeric_limits<std::size_t>::max());
  if (vertices.rows() != rules)
    throw OptionError("controller", std::to_string(vertices.rows()) + " control vertices for a grid of " +
                std::to_string(rules) + " rules");
  vertices_ = std::move(vertices);
}

void BsplineController::set_knots(std::vector<KnotVector> knots) {
  if (knots.size() != knots_.size()) throw OptionError("controller", "wrong number of knot vectors");
  for (std::size_t j = 0; j < knots.size(); ++j)
    if (knots[j].count() != knots_[j].count() || knots[j].order() != knots_[j].order())
      throw OptionError("controller", "new knots must keep the count and order of the old");
  knots_ = std::move(knots);
}

std::vector<int> BsplineController::term_indices(Eigen::Index rule) const {
  std::vector<int> idx(knots_.size());
  for (std::size_t j = 0; j < knots_.size(); ++j) {
    idx[j] = static_cast<int>(rule / strides_[j]);
    rule %= strides_[j];
  }
  return idx;
}

Eigen::Index BsplineController::rule_index(const std::vector<int>& idx) const {
  if (idx.size() != knots_.size()) throw OptionError("controller", "a rule needs one term index per input");
  Eigen::Index r = 0;
  for (std::size_t j = 0; j < idx.size(); ++j) {
    if (idx[j] < 0 || idx[j] >= knots_[j].count()) throw OptionError("controller", "term index out of range");
    r += idx[j] * strides_[j];
  }
  return r;
}

namespace {
// Each input's firing terms: its k basis values at p_j (B[j]), and the first firing rule.
struct Terms {
  double B[kMaxInputs][kMaxOrder];
  int order[kMaxInputs];
  Eigen::Index base = 0;
  std::uint32_t outside = 0;  // bit j: p_j outside input j's knot range (clamped)
};

Terms firing_terms(const std::vector<KnotVector>& knots, const std::array<Eigen::Index, kMaxInputs>& strides,
                   const double* p) noexcept {
  Terms t;
  for (std::size_t j = 0; j < knots.size(); ++j) {
    const auto& kv = knots[j];
    if (!(p[j] >= kv.lower() && p[j] <= kv.upper())) t.outside |= 1u << j;
    t.base += kv.basis(p[j], t.B[j]) * strides[j];
    t.order[j] = kv.order();
  }
  return t;
}

// Odometer over the firing rules: calls visit(rule, strength, B, k) for each of the Π_{j<n−1} k_j
// combinations of the leading inputs' terms — the last input's k rules are contiguous from `rule`.
template <typename Visit>
void for_each_firing(const Terms& t, int n, const std::array<Eigen::Index, kMaxInputs>& strides, Visit&& visit) {
  int digit[kMaxInputs] = {};
  double partial[kMaxInputs + 1];
  Eigen::Index offs[kMaxInputs + 1];
  partial[0] = 1.0;
  offs[0] = t.base;
  for (int j = 0; j < n - 1; ++j) {
    partial[j + 1] = partial[j] * t.B[j][0];
    offs[j + 1] = offs[j];
  }
  const int last = n - 1;
  for (;;) {
    visit(offs[last], partial[last], t.B[last], t.order[last]);
    int j = last - 1;
    while (j >= 0 && ++digit[j] == t.order[j]) digit[j--] = 0;
    if (j < 0) break;
    for (int jj = j; jj < last; ++jj) {
      partial[jj + 1] = partial[jj] * t.B[jj][digit[jj]];
      offs[jj + 1] = offs[jj] + digit[jj] * strides[static_cast<std::size_t>(jj)];
    }
  }
}

// y_o = Σ_rules strength · v_o, gathered in contiguous blocks. The trailing inputs whose every basis
// function fires (count == order: one knot span) and the input before them span one contiguous run
// of L vertices for each combination of the other, leading inputs' terms: the run is weighted by a
// kernel K (the outer product of those inputs' basis values) and the leading terms are expanded into
// a table (weights W, offsets O) — per output M dot products of length L. With no such trailing input
// L is the last input's order (3 taps, unrolled as before); an 8-component model's 3,3,3 tail makes
// L = 81 and M = 81 instead of 2,187 gathers of 3. false when the table would exceed kTable.
constexpr int kTable = 256;    // e.g. 3^5 for five leading order-3 inputs; more falls back to the odometer
constexpr int kKernel = 1024;  // the longest contiguous run weighted at once
bool evaluate_by_table(const Terms& t, int n, const std::vector<KnotVector>& knots,
                       const std::array<Eigen::Index, kMaxInputs>& strides, const Eigen::MatrixXd& V, double* y) noexcept {
  // the kernel: the taps of input g − 1 times the full trailing inputs g..n−1 (as many as fit in kKernel)
  int g = n;
  Eigen::Index full = 1;
  while (g > 1 && knots[static_cast<std::size_t>(g - 1)].count() == t.order[g - 1] &&
         full * knots[static_cast<std::size_t>(g - 1)].count() * t.order[g - 2] <= kKernel)
    full *= knots[static_cast<std::size_t>(--g)].count();
  const int d = g - 1;  // the input whose taps lead the run
  int M = 1;
  for (int j = 0; j < d; ++j) {
    M *= t.order[j];
    if (M > kTable) return false;
  }
  double K[kKernel];
  int L = t.order[d];
  for (int i = 0; i < L; ++i) K[i] = t.B[d][i];
  for (int j = d + 1; j < n; ++j) {  // K ⊗ B[j], the later input varying fastest as in the vertex layout
    const int k = t.order[j];
    for (int i = L - 1; i >= 0; --i)
      for (int r = k - 1; r >= 0; --r) K[i * k + r] = K[i] * t.B[j][r];
    L *= k;
  }
  double W[kTable];
  Eigen::Index O[kTable];
  W[0] = 1, O[0] = t.base, M = 1;
  for (int j = 0; j < d; ++j) {  // the terms of input j times the table so far; term 0 last (in place)
    const auto stride = strides[static_cast<std::size_t>(j)];
    for (int s = t.order[j] - 1; s >= 0; --s)
      for (int m = 0; m < M; ++m) {
        W[s * M + m] = W[m] * t.B[j][s];
        O[s * M + m] = O[m] + s * stride;
      }
    M *= t.order[j];
  }
  const Eigen::Map<const Eigen::VectorXd> kernel(K, L);
  for (Eigen::Index o = 0; o < V.cols(); ++o) {
    const double* v = V.col(o).data();
    double s[4] = {0, 0, 0, 0};
    for (int m = 0; m < M; ++m) {
      const double* r = v + O[m];
      double a = 0;
      if (L == 3)  // order 3 and no full trailing input, the paper's case: the taps unrolled
        a = K[0] * r[0] + K[1] * r[1] + K[2] * r[2];
      else if (L <= 8)
        for (int i = 0; i < L; ++i) a += K[i] * r[i];
      else
        a = kernel.dot(Eigen::Map<const Eigen::VectorXd>(r, L));  // SIMD over the run
      s[m & 3] += W[m] * a;
    }
    y[o] = (s[0] + s[1]) + (s[2] + s[3]);
  }
  return true;
}
}  // namespace

std::string grid_text(const std::vector<KnotVector>& knots) {
  std::string grid;
  for (const auto& k : knots) grid += (grid.empty() ? "" : "x") + std::to_string(k.count());
  return grid;
}

std::uint32_t BsplineController::evaluate(const double* p, double* y) const noexcept {
  const int q = outputs();
  for (int o = 0; o < q; ++o) y[o] = 0.0;
  for (int j = 0; j < inputs(); ++j)
    if (!std::isfinite(p[j])) {
      for (int o = 0; o < q; ++o) y[o] = std::numeric_limits<double>::quiet_NaN();
      return ~0u >> (32 - inputs());
    }
  const Terms t = firing_terms(knots_, strides_, p);
  if (evaluate_by_table(t, inputs(), knots_, strides_, vertices_, y)) return t.outside;
  const double* V = vertices_.data();
  const Eigen::Index R = vertices_.rows();
  for_each_firing(t, inputs(), strides_, [&](Eigen::Index off, double w, const double* b, int k) {
    for (int o = 0; o < q; ++o) {
      const double* v = V + o * R + off;
      double acc = 0;
      for (int i = 0; i < k; ++i) acc += b[i] * v[i];
      y[o] += w * acc;
    }
  });
  return t.outside;
}

int BsplineController::firing(const double* p, Eigen::Index* rules, double* strengths) const noexcept {
  int count = 0;
  for_each_firing(firing_terms(knots_, strides_, p), inputs(), strides_, [&](Eigen::Index off, double w, const double* b, int k) {
    for (int t = 0; t < k; ++t) {
      rules[count] = off + t;
      strengths[count++] = w * b[t];
    }
  });
  return count;
}

Eigen::VectorXd BsplineController::evaluate(const Eigen::VectorXd& p) const {
  if (p.size() != inputs())
    throw OptionError("controller", "an input of " + std::to_string(p.size()) + " values, the controller takes " +
                std::to_string(inputs()));
  Eigen::VectorXd y(outputs());
  evaluate(p.data(), y.data());
  return y;
}

Eigen::MatrixXd BsplineController::evaluate_all(const Eigen::MatrixXd& P) const {
  if (P.cols() != inputs())
    throw OptionError("controller", "inputs of " + std::to_string(P.cols()) + " columns, the controller takes " +
                std::to_string(inputs()));
  Eigen::MatrixXd Y(P.rows(), outputs());
  Eigen::VectorXd p(inputs()), y(outputs());
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    p = P.row(i).transpose();
    evaluate(p.data(), y.data());
    Y.row(i) = y.transpose();
  }
  return Y;
}

std::string BsplineController::rules_text(const std::vector<std::string>& in, const std::vector<std::string>& out,
                                          Eigen::Index max_rules) const {
  std::ostringstream s;
  s.precision(4);
  s << "# linguistic terms X^j_i: support [t_i, t_{i+k}] of basis function i on input j\n";
  for (int j = 0; j < inputs(); ++j) {
    const auto& kv = knots_[static_cast<std::size_t>(j)];
    const std::string name = j < static_cast<int>(in.size()) ? in[static_cast<std::size_t>(j)] : "p" + std::to_string(j + 1);
    s << name << " (order " << kv.order() << "):";
    for (int i = 0; i < kv.count(); ++i)
      s << " X" << j + 1 << "_" << i << "=[" << kv.knots()[static_cast<std::size_t>(i)] << ","
        << kv.knots()[static_cast<std::size_t>(i + kv.order())] << "]";
    s << "\n";
  }
  s << "# rules\n";
  const Eigen::Index n = max_rules < 0 ? rules() : std::min(rules(), max_rules);
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto idx = term_indices(r);
    s << "IF ";
    for (int j = 0; j < inputs(); ++j) {
      const std::string name = j < static_cast<int>(in.size()) ? in[static_cast<std::size_t>(j)] : "p" + std::to_string(j + 1);
      s << (j ? " AND " : "") << name << " IS X" << j + 1 << "_" << idx[static_cast<std::size_t>(j)];
    }
    s << " THEN ";
    for (int o = 0; o < outputs(); ++o) {
      const std::string name = o < static_cast<int>(out.size()) ? out[static_cast<std::size_t>(o)] : "y" + std::to_string(o + 1);
      s << (o ? " AND " : "") << name << " IS " << vertices_(r, o);
    }
    s << "\n";
  }
  if (n < rules()) s << "# … " << rules() - n << " more rules\n";
  return s.str();
}

}  // namespace eigenskill
