// Internal to the experiments: the folder an experiment works in — the user's --out folder, or a
// private temporary folder (mkdtemp, removed when the experiment ends) — and its training data.
#pragma once

#include <string>
#include <vector>

#include "eigenskill/sim.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill::experiments::detail {

class Workspace {
 public:
  // `out` empty: a fresh private folder under the temporary directory.
  Workspace(const std::string& out, const std::string& name);
  ~Workspace();
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;
  std::string path(const std::string& file) const;  // a file inside the folder
  bool kept() const { return !temporary_; }          // false: the folder goes when the experiment ends
  // Records the scenario's training data on `grid` (empty: the scenario's grid), and the more grids.
  // samples > 0: uniform random poses instead of the grid; check_frames as Design's (−1: automatic)
  std::string collect(sim::ScenarioCell& cell, const std::vector<int>& grid, const ProgressFn& progress,
                      const std::vector<sim::CollectOptions::Grid>& more = {}, int samples = 0, int check_frames = 0) const;
  // `samples` uniform random poses of `seed` into <scenario>_offgrid: frames off the training design
  std::string collect_offgrid(sim::ScenarioCell& cell, int samples, std::uint64_t seed, const ProgressFn& progress) const;

 private:
  std::string dir_;
  bool temporary_ = false;
};

}  // namespace eigenskill::experiments::detail
