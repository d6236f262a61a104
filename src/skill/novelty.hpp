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
// eigenspace is fitted with fit_fold(rows) from the frames of the other folds.
Novelty calibrate_novelty(const Eigenspace& full, const PatternSource& patterns, Eigen::Index frames,
                          const SkillOptions& opt,
                          const std::function<Eigenspace(const std::vector<Eigen::Index>&)>& fit_fold,
                          const ProgressFn& progress);

// Distance of projection p (N values) to the nearest row of P, using `d2` (P.rows() values) as
// scratch. No allocation.
double nearest_distance(const Eigen::MatrixXd& P, const float* p, Eigen::Ref<Eigen::VectorXd> d2) noexcept;

}  // namespace eigenskill::detail
