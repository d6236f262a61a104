// Internal: the nearest training projection of the novelty calibration (docs/novelty.md), which
// measures every held-out frame's distance to the other folds' projections. A k-d tree (Bentley
// 1975; Friedman, Bentley & Finkel 1977) instead of a scan of them all: k frames cost about
// k log k instead of k². The projections of a skill lie near the manifold of its poses (3–6
// degrees of freedom) however many eigenvectors N span them, so whole boxes of them are skipped;
// spread over all N directions the search tends to the scan, so its work is counted.
//
// Exact: the distance to a row is summed as the scan sums it, and a box is skipped only when the
// lower bound of its distance is beyond the best so far by more than rounding — so the minimum is
// the same double as the scan's.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace eigenskill::detail {

class NearestTree {
 public:
  static constexpr Eigen::Index kLeafRows = 32;  // a leaf: its N columns of squares are vector loops

  // Over the rows of P, rounded to float as distance_rows rounds them. Rows with NaN are left
  // out: the scan's distance to them is NaN, never the nearest. `others`: for nearest_other2.
  explicit NearestTree(const Eigen::MatrixXd& P, bool others = false);

  // A held-out frame's: min over the rows of Σ_j (P(r, j) − p_j)², each term and sum as
  // nearest_distance computes them; +inf when there is no row or p holds NaN.
  double nearest2(const float* p, std::int64_t& evaluations) const noexcept;
  // A training frame's: min over the rows r ≠ i of (P.row(r) − P.row(i)).squaredNorm(), as the
  // calibration without folds computed it; +inf when there is none (or row i holds NaN). A row
  // equal to row i is another frame, at 0. Only on a tree made with `others`.
  double nearest_other2(Eigen::Index i, std::int64_t& evaluations) const noexcept;
  // Both add the distances they evaluated (to rows and to boxes, N coordinates each) to
  // `evaluations`, and allocate nothing.

  // The first row (in tree order) of the leaf whose side of every split p lies on. Searches in
  // this order share their boxes and leaves in the cache: several times faster on large trees.
  Eigen::Index leaf_of(const float* p) const noexcept;
  // Row of P at each place in tree order (the rows left out are not in it).
  const std::vector<Eigen::Index>& tree_order() const noexcept { return id_; }

  // Distances evaluated by the constructor (each row once per level: the boxes).
  std::int64_t build_evaluations() const noexcept { return build_evaluations_; }
  // The least evaluations of a tree over `rows` rows and of `queries` searches in it: building
  // it, and for each search the boxes on one path from the root to a leaf and one row.
  static double least_evaluations(Eigen::Index rows, Eigen::Index queries);

 private:
  struct Node {
    Eigen::Index begin = 0, rows = 0;  // rows begin … begin + rows − 1 in tree order; begin a multiple of kLeafRows
    int left = -1, right = -1;         // children (-1: a leaf)
    int split = 0;                     // the coordinate the children are split on …
    float at = 0;                      // … the left child's rows <= at <= the right child's
  };
  struct Scratch;
  int build(Eigen::Index begin, Eigen::Index end, Scratch& s);
  double box_distance2(int node, const float* q) const noexcept;
  template <typename Leaf>
  double search(const float* q, std::int64_t& evaluations, const Leaf& leaf) const noexcept;

  Eigen::Index N_ = 0;
  std::vector<Node> nodes_;       // nodes_[0] the root
  std::vector<float> box_;        // per node: N lower bounds, then N upper bounds
  // The rows in tree order: row-major (the build; with `others`, the queries), in blocks of
  // kLeafRows rows, each block's N columns one after the other, the last padded with +inf
  // (distance_rows' layout), and with `others` in double for the scan's expression.
  using Rows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Rows rows_;
  Eigen::MatrixXf blocks_;
  Eigen::MatrixXd others_;
  std::vector<Eigen::Index> id_;     // tree order → row of P
  std::vector<Eigen::Index> place_;  // with `others`: row of P → tree order (-1: left out)
  std::int64_t build_evaluations_ = 0;
};

}  // namespace eigenskill::detail
