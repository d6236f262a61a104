// Internal to the command: the options of a collection's design, shared by `collect --robot`
// and `sim collect` (one code path, collect.hpp).
#pragma once

#include "common.hpp"
#include "eigenskill/collect.hpp"

namespace eigenskill::cli {

struct DesignArgs {
  std::vector<std::string> grids;
  int samples = 0, check_frames = -1;
  std::string design = "auto";
  double range_scale = 1;
  std::uint64_t seed = 1;
  bool resume = false, overwrite = false;

  void add_to(CLI::App* s, bool seed_flag = true) {
    s->add_option("--grid", grids,
                  "points per axis, e.g. 7,7,7; again with @SCALE for a denser grid near the goal (a local scenario, "
                  "§6), e.g. --grid 7,7,7 --grid 6,6,6@0.25; a scale per axis narrows some axes only, e.g. "
                  "--grid 7,7,5,7 --grid 5,5,5,5@0.15,0.15,1,0.15 (x, y, θ near the goal, the whole depth range)");
    s->add_option("--samples", samples, "the number of poses of a random or Sobol design (grid: about this many)");
    s->add_option("--design", design,
                  "where the poses are: grid (§4.2), random (uniform in the box), sobol (low-discrepancy; fewest "
                  "frames for ≥ 4 axes), auto (grid, random with --samples)")
        ->capture_default_str();
    s->add_option("--check-frames", check_frames,
                  "frames at the poses of a Sobol set, recorded after the design into OUT/check and never trained on: train states the "
                  "model's validation RMS and refusal rate on them, between the design's poses (-1: 5% of a grid's poses, "
                  "64..256, from 100 poses on; none beside a random or Sobol design; 0: none)")
        ->capture_default_str();
    s->add_option("--range-scale", range_scale, "scale of the displacement range")->capture_default_str();
    if (seed_flag) s->add_option("--seed", seed, "seed of the random and Sobol designs")->capture_default_str();
    s->add_flag("--resume", resume,
                "continue an interrupted collection in --out from its last complete frame (same design options)");
    s->add_flag("--overwrite", overwrite, "replace a dataset already in --out (else refused)");
  }
  Design make() const {
    Design d;
    d.kind = design_kind_from_string(design);
    d.samples = samples;
    d.seed = seed;
    d.range_scale = range_scale;
    d.check_frames = check_frames;
    for (std::size_t i = 0; i < grids.size(); ++i) {  // COUNTS[@SCALE]
      const auto at = grids[i].find('@');
      Design::Grid g{split_ints(grids[i].substr(0, at), "--grid"), {range_scale}};
      if (at != std::string::npos) g.scale = split_numbers(grids[i].substr(at + 1), "--grid");
      if (i == 0) {
        if (g.scale.size() != 1)
          throw UsageError("--grid " + grids[i] + ": the first grid takes one scale (COUNTS@SCALE); per-axis scales are for the grids after it");
        d.grid = g.counts, d.range_scale = g.scale[0];
      } else
        d.more_grids.push_back(g);
    }
    return d;
  }
  // The report's lines: frames, the resume, the goal check.
  static void print(const CollectReport& r, const std::string& out) {
    if (r.resumed_from) fmt::print("resumed at frame {}; ", r.resumed_from);
    fmt::print("{} frames in {}{} ({} taken now)\n", r.frames, out,
               r.check_frames ? fmt::format(" + {} check frames in {}/{}", r.check_frames, out, kCheckFolder) : "", r.taken);
    if (r.goal_change_at_resume >= 0)
      fmt::print("the goal placed again differs from the first by {:.2f} gray levels RMS\n", r.goal_change_at_resume);
    fmt::print("back at the goal: the frame differs from the first goal frame by {:.2f} gray levels RMS{}\n", r.goal_change,
               r.goal_change > 8 ? " — more than noise: did the robot lose a step, or the scene change?" : "");
  }
};

}  // namespace eigenskill::cli
