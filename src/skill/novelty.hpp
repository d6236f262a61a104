// Internal: calibration of the novelty tests (docs/novelty.md) — the distance from the eigenspace
// (DFFS) and the distance to the nearest training projection within it (DIFS), both measured on
// training frames held out of their fold's eigenspace, so the thresholds see frames the
// eigenspace was not fitted to.
#pragma once

#include <functional>

#include "eigenskill/skill.hpp"

namespace eigenskill::detail {

// Writes the preprocessed pattern of training frame `row` into `out` (dim floats).
using PatternSource = std::function<void(Eigen::Index row, float* out)>;

// The number of eigenvectors the tests use: N = max(n, novelty_components), capped by what a
// fold's frames and the pattern size support.
int novelty_components(const SkillOptions& opt, Eigen::Index frames, Eigen::Index dim);

// Calibrates the tests of `full` (the eigenspace of all k frames, N components). Each fold's
// eigenspace is fitted with fit_fold(rows) from the frames of the other folds. `labels` (k × q, the
// poses) find the frames' neighbours on a grid design for the distance test between them
// (between_sample_distances).
Novelty calibrate_novelty(const Eigenspace& full, const PatternSource& patterns, Eigen::Index frames,
                          const Eigen::MatrixXd& labels, const SkillOptions& opt,
                          const std::function<Eigenspace(const std::vector<Eigen::Index>&)>& fit_fold,
                          const ProgressFn& progress);

// A grid design's neighbours: for each axis (an output with more than one value), each frame's
// neighbour along it — the frame with the next label up, else down, every other label equal (-1:
// none) — and the frames with a neighbour on every axis.
struct GridNeighbours {
  std::vector<Eigen::Index> axes;               // output columns
  std::vector<std::vector<Eigen::Index>> next;  // [axis][frame]
  std::vector<Eigen::Index> framed;
};
GridNeighbours grid_neighbours(const Eigen::MatrixXd& labels);

// The distance test between the samples of a grid (issue 29): a frame at a random pose between
// grid points is up to half a step from its nearest grid point on every axis at once, while a
// held-out grid point keeps its neighbours one step away on each axis — on an axis the camera
// barely resolves (depth) they are near-duplicates, and thresholds from held-out frames refused 95%
// of the frames between them. For each frame with a neighbour on every axis of the design (the
// next label up, else down, all others equal) and `samples` random u ∈ [0, ½]^q: the distance
// ‖Σ_a u_a (p_neighbour(a) − p_i)‖ of the pose that far towards the neighbours, the projection taken
// as linear between grid points, with the frame it starts from (at most 20,000 samples: a stride
// through the frames). Empty unless at least half the frames have such neighbours.
struct BetweenSample {
  Eigen::Index frame;
  double distance;
};
std::vector<BetweenSample> between_sample_distances(const Eigen::MatrixXd& projections, const Eigen::MatrixXd& labels,
                                                    int samples);

// Thresholds from check frames (poses off the training design, not trained on): their residuals and
// projections (rows × N) against the training projections in nv, after calibrate_novelty. Raises
// nv's thresholds to the check frames' 99th percentiles where those are higher, and sets the false-
// refusal rate measured on them, each frame against the thresholds set without it, and nv.check_frames.
void calibrate_novelty_on_check(Novelty& nv, const Eigen::VectorXd& residuals, const Eigen::MatrixXd& projections,
                                Eigen::Index dim, const SkillOptions& opt);

// The training projections as the distance test reads them: float (the online projection is
// float already; beyond the float range they saturate), in blocks of kDistanceRows rows, each
// block's N columns one after the other (column b·N + j: rows b·kDistanceRows … of column j), the
// last block padded with +inf. A block's squared distances are then kept across its N columns
// (not a vector per column), the blocks are one sequential stream, and a padded row is never the
// nearest.
inline constexpr Eigen::Index kDistanceRows = 64;
Eigen::MatrixXf distance_rows(const Eigen::MatrixXd& P);

// Distance of projection p (N values) to the nearest training projection in R = distance_rows(P)
// (0 when there is none). No allocation.
double nearest_distance(const Eigen::MatrixXf& R, Eigen::Index N, const float* p) noexcept;

}  // namespace eigenskill::detail
