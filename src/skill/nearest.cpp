// The k-d tree of the novelty calibration (nearest.hpp): split on the coordinate of the largest
// spread at a multiple of kLeafRows rows (so every leaf but the last is full), a tight box per
// node, and a depth-first search that enters the child on the query's side first.
#include "nearest.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace eigenskill::detail {
using Eigen::Index;

namespace {
constexpr Index B = NearestTree::kLeafRows;
// A box is skipped when its bound exceeds the best by this fraction, not merely reaches it: the
// bound is summed in another order, and the compiler may fuse d·d + s into one rounding in one
// loop and not in another; sums of N non-negative terms rounded either way differ by at most ~2N
// units of rounding (N ≤ 256: below 1e-13).
constexpr double kSlack = 1e-12;

// Rows in the left child of a node of `rows` rows: half of its leaves, rounded down.
Index left_rows(Index rows) { return (rows + B - 1) / B / 2 * B; }

std::int64_t build_cost(Index rows) {  // each row once per level
  return rows <= B ? rows : rows + build_cost(left_rows(rows)) + build_cost(rows - left_rows(rows));
}

std::size_t at(Index i) { return static_cast<std::size_t>(i); }
}  // namespace

struct NearestTree::Scratch {
  std::vector<std::pair<float, Index>> keys;  // a node's split coordinate and place
  Rows rows;
  std::vector<Index> ids;
};

NearestTree::NearestTree(const Eigen::MatrixXd& P, bool others) : N_(P.cols()) {
  // rounded as distance_rows rounds: beyond the float range they saturate (a cast beyond it is undefined)
  constexpr double top = std::numeric_limits<float>::max();
  const Eigen::Array<bool, Eigen::Dynamic, 1> nan = P.array().isNaN().rowwise().any();
  for (Index i = 0; i < P.rows(); ++i)
    if (!nan[i]) id_.push_back(i);
  const auto n = static_cast<Index>(id_.size());
  rows_.resize(n, N_);
  constexpr Index tile = 256;  // rows of P read column by column while their rows here stay in the cache
  for (Index r0 = 0; r0 < n; r0 += tile)
    for (Index j = 0; j < N_; ++j)
      for (Index r = r0; r < std::min(n, r0 + tile); ++r)
        rows_(r, j) = static_cast<float>(std::clamp(P(id_[at(r)], j), -top, top));
  if (n > 0 && N_ > 0) {  // (without coordinates every row is at 0: no tree)
    const auto nodes = at(2 * ((n + B - 1) / B) - 1);
    nodes_.reserve(nodes);
    box_.reserve(nodes * at(2 * N_));
    Scratch s;
    s.keys.reserve(at(n));
    s.rows.resize(n, N_);
    s.ids.resize(at(n));
    build(0, n, s);
  }
  blocks_ = Eigen::MatrixXf::Constant(B, (n + B - 1) / B * N_, INFINITY);
  for (Index r = 0; r < n; ++r) blocks_.row(r % B).segment(r / B * N_, N_) = rows_.row(r);
  if (others) {
    place_.assign(at(P.rows()), -1);
    for (Index r = 0; r < n; ++r) place_[at(id_[at(r)])] = r;
    others_ = rows_.cast<double>();
  } else {
    rows_.resize(0, 0);  // the build's: searches read the blocks
  }
}

// Builds the node of rows begin … end − 1 and its subtree, and puts those rows in tree order.
int NearestTree::build(Index begin, Index end, Scratch& s) {
  const int node = static_cast<int>(nodes_.size());
  nodes_.push_back({begin, end - begin, -1, -1});
  box_.resize(box_.size() + at(2 * N_));
  float* lo = box_.data() + at(2 * N_) * at(node);
  float* hi = lo + N_;
  std::fill_n(lo, N_, INFINITY);
  std::fill_n(hi, N_, -INFINITY);
  for (Index r = begin; r < end; ++r)
    for (Index j = 0; j < N_; ++j) {
      const float x = rows_(r, j);
      lo[j] = std::min(lo[j], x), hi[j] = std::max(hi[j], x);
    }
  build_evaluations_ += end - begin;
  if (end - begin <= B) return node;
  Index split = 0;  // the coordinate of the largest spread (in double: a float difference may overflow)
  for (Index j = 1; j < N_; ++j)
    if (double(hi[j]) - lo[j] > double(hi[split]) - lo[split]) split = j;
  // the left child's rows are the least in that coordinate (ties by place: the same tree with any
  // standard library)
  s.keys.clear();
  for (Index r = begin; r < end; ++r) s.keys.emplace_back(rows_(r, split), r);
  const Index mid = begin + left_rows(end - begin);
  std::nth_element(s.keys.begin(), s.keys.begin() + (mid - begin), s.keys.end());
  for (Index t = 0; t < end - begin; ++t) {  // the rows in that order, through the scratch rows
    const Index r = s.keys[at(t)].second;
    s.rows.row(t) = rows_.row(r);
    s.ids[at(t)] = id_[at(r)];
  }
  rows_.middleRows(begin, end - begin) = s.rows.topRows(end - begin);
  std::copy_n(s.ids.begin(), end - begin, id_.begin() + begin);
  const float at_mid = s.keys[at(mid - begin)].first;  // the right child's least
  const int left = build(begin, mid, s);
  const int right = build(mid, end, s);
  nodes_[at(node)] = {begin, end - begin, left, right, static_cast<int>(split), at_mid};
  return node;
}

// The least squared distance of a point of the node's box: the box's nearest point has rows'
// coordinates and rounding is monotone, so no row of the box sums to less than this (up to
// kSlack: this sum runs in eight lanes, another order).
double NearestTree::box_distance2(int node, const float* q) const noexcept {
  const float* lo = box_.data() + at(2 * N_) * at(node);
  const float* hi = lo + N_;
  constexpr int L = 8;
  double s[L] = {};
  const auto add = [&](Index j, int lane) {
    const double x = q[j];
    const double g = std::max(lo[j] - x, 0.0) + std::max(x - hi[j], 0.0);  // one of them is 0
    s[lane] += g * g;
  };
  Index j = 0;
  for (; j + L <= N_; j += L)
    for (int t = 0; t < L; ++t) add(j + t, t);
  for (int t = 0; j < N_; ++j, ++t) add(j, t);
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}

// Depth-first, the child on the query's side of the split first: its rows often bring the best
// below the other child's box. A node's own box is measured when it is taken from the stack, and
// only if its parent's bound (never more than its own) has not ruled it out already.
// leaf(node, best) lowers best to the least distance of the leaf's rows.
template <typename Leaf>
double NearestTree::search(const float* q, std::int64_t& evaluations, const Leaf& leaf) const noexcept {
  double best = INFINITY;
  if (nodes_.empty()) return best;
  struct Visit {
    int node;
    double parent_bound;
  };
  Visit stack[128];  // one waiting sibling per level: enough for 2^127 leaves
  int top = 0;
  stack[top++] = {0, 0.0};
  while (top > 0) {
    const Visit v = stack[--top];
    const auto skip = [&](double bound) { return bound >= best * (1 + kSlack); };  // no row of the box is nearer
    if (skip(v.parent_bound)) continue;
    const double bound = box_distance2(v.node, q);
    evaluations += 1;
    if (skip(bound)) continue;
    const Node& nd = nodes_[at(v.node)];
    if (nd.left < 0) {
      leaf(nd, best);
      evaluations += nd.rows;
      continue;
    }
    const bool left_first = q[nd.split] <= nd.at;
    stack[top++] = {left_first ? nd.right : nd.left, bound};
    stack[top++] = {left_first ? nd.left : nd.right, bound};
  }
  return best;
}

double NearestTree::nearest2(const float* p, std::int64_t& evaluations) const noexcept {
  if (N_ == 0) return id_.empty() ? INFINITY : 0.0;
  for (Index j = 0; j < N_; ++j)
    if (std::isnan(p[j])) return INFINITY;  // the scan's distances are all NaN: none is the nearest
  return search(p, evaluations, [&](const Node& nd, double& best) {
    // nearest_distance's block loop: the squares of one column at a time, a row's summed in order
    double d2[B] = {};
    const float* c = blocks_.data() + nd.begin * N_;  // column begin / B · N: the leaf's block
    for (Index j = 0; j < N_; ++j, c += B) {
      const double pj = p[j];
      for (Index i = 0; i < B; ++i) d2[i] += (c[i] - pj) * (c[i] - pj);
    }
    for (Index i = 0; i < nd.rows; ++i) best = std::min(best, d2[i]);
  });
}

double NearestTree::nearest_other2(Index i, std::int64_t& evaluations) const noexcept {
  if (i < 0 || i >= static_cast<Index>(place_.size()) || place_[at(i)] < 0 || others_.rows() == 0) return INFINITY;
  if (N_ == 0) return id_.size() > 1 ? 0.0 : INFINITY;
  const Index self = place_[at(i)];
  return search(rows_.row(self).data(), evaluations, [&](const Node& nd, double& best) {
    for (Index r = nd.begin; r < nd.begin + nd.rows; ++r)  // the expression of the calibration's scan
      if (r != self) best = std::min(best, (others_.row(r) - others_.row(self)).squaredNorm());
  });
}

Index NearestTree::leaf_of(const float* p) const noexcept {
  if (nodes_.empty()) return 0;
  const Node* nd = &nodes_[0];
  while (nd->left >= 0) nd = &nodes_[at(p[nd->split] <= nd->at ? nd->left : nd->right)];
  return nd->begin;
}

double NearestTree::least_evaluations(Index rows, Index queries) {
  if (rows <= 0) return 0;
  double boxes = 1;  // on the path to the shallowest leaf: the left child has the fewer leaves
  for (Index r = rows; r > B; r = left_rows(r)) ++boxes;
  return static_cast<double>(build_cost(rows)) + static_cast<double>(queries) * (boxes + 1);
}

}  // namespace eigenskill::detail
