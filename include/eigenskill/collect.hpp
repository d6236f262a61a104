// eigenskill/collect.hpp — the offline phase on any robot (§4.2, §7): "training motion can be
// programmed so that representative images can be generated automatically; the only work for
// the user is to place the object or robot so that the grasping or inserting pose is correct".
// From the goal pose the robot is moved through a design of displacements by relative moves;
// each pose gives one frame and its label, the move back to the goal. Every frame is on disk
// before the next move, so an interrupted collection continues where it stopped (resume).
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "eigenskill/cell.hpp"
#include "eigenskill/error.hpp"

namespace eigenskill {

// One axis a hand can be displaced along, in the goal pose's hand frame (x right, y forward,
// z up [mm]; roll, pitch, theta = yaw [deg]): its name, the output column of its label and unit.
struct EIGENSKILL_EXPORT PoseAxis {
  std::string name, output, unit;
  int pose = 0;  // its place in (x y z roll pitch yaw)
};
// The axes named (x, y, z, roll, pitch, theta or yaw), in that order; throws OptionError naming
// `field` for an unknown or repeated name.
EIGENSKILL_EXPORT std::vector<PoseAxis> pose_axes(const std::vector<std::string>& names, const std::string& field = "dof");

// Where the frames are taken: displacements from the goal within ±range per axis.
enum class DesignKind {
  automatic,  // grid, or random when samples > 0
  grid,       // §4.2's regular grid, the last axis fastest (with samples: about that many points)
  random,     // uniform in the box
  sobol,      // a Sobol low-discrepancy sequence (Joe & Kuo's direction numbers), digitally shifted by the seed
};
EIGENSKILL_EXPORT std::string to_string(DesignKind k);
EIGENSKILL_EXPORT DesignKind design_kind_from_string(const std::string& s);  // throws OptionError

struct EIGENSKILL_EXPORT Design {
  DesignKind kind = DesignKind::automatic;
  std::vector<int> grid;  // points per axis (empty: the caller's default)
  int samples = 0;        // random and sobol: the number of poses; grid: about this many
  std::uint64_t seed = 1;
  double range_scale = 1.0;
  // More grids recorded after the first, each over ±scale × range: dense data near the goal for a
  // local scenario (§6; train --scenarios), e.g. {{6, 6, 6}, {0.25}}. One scale for every axis, or
  // one per axis: {0.15, 0.15, 1, 0.15} narrows x, y and θ and keeps the whole depth range (a
  // scenario for the depth a hand camera resolves once the others are near the goal).
  struct Grid {
    std::vector<int> counts;
    std::vector<double> scale{1.0};
    int samples = 0;  // > 0: a Sobol set of this many poses in the box instead of the counts (check frames)
  };
  std::vector<Grid> more_grids;
  // Frames beside the design, recorded after it into the folder's check/ dataset (dataset.hpp's
  // kCheckFolder) at the poses of Sobol sets: never trained on, they state the model's figures
  // where a user's poses are, between the design's (train takes them when the folder has them).
  // The folds of a grid hold out grid points: on a 4-axis grid they stated 0.7-0.9x the error
  // measured between them. −1: automatic — beside a grid of 100 poses or more 5% of them as a
  // power of two, 64..256, over its box, and beside each more grid of 100 poses or more 32..256
  // over that grid's box (its local scenario's figures); none beside a random or Sobol design,
  // whose held-out folds are such poses already. N: N over the whole box.
  int check_frames = -1;
  std::optional<OptionError> check(std::size_t axes) const;
  // The number of check frames beside a design of `design_poses` poses (check_frames resolved).
  std::size_t check_count(std::size_t design_poses) const;
  // The check poses: a Sobol set in the box ±range × range_scale, then one in each more grid's box
  // (automatic check_frames), of seeds of their own.
  std::vector<Eigen::VectorXd> check_poses(const Eigen::VectorXd& range, std::size_t design_poses) const;
  // The displacements, in order (deterministic for a seed). Throws OptionError as check does.
  std::vector<Eigen::VectorXd> poses(const Eigen::VectorXd& range, const std::vector<int>& default_grid = {}) const;
  std::string str() const;  // "grid 7,7,7 seed 1 ..." — stored in the dataset, compared on resume
};

// A Sobol point set: n points in [0, 1)^dims, dims ≤ 12 (throws OptionError beyond).
EIGENSKILL_EXPORT Eigen::MatrixXd sobol_points(std::size_t n, std::size_t dims, std::uint64_t seed);

struct EIGENSKILL_EXPORT CollectPlan {
  std::vector<std::string> outputs, units;  // the label columns (the move back to the goal) and their units
  Eigen::VectorXd range;                    // ±range per output
  Design design;
  std::vector<int> default_grid;            // the grid when the design names none
  std::vector<std::string> image_columns{"image"};
  std::vector<std::string> inputs;          // names of the frame's numeric values, kept as columns
  std::map<std::string, std::string> input_units;
  bool overwrite = false;  // replace a dataset already in the folder
  bool resume = false;     // continue an interrupted collection in the folder
  std::optional<OptionError> check() const;
};

struct EIGENSKILL_EXPORT CollectReport {
  std::size_t frames = 0;        // frames in the dataset now
  std::size_t taken = 0;         // of them taken by this call
  std::size_t resumed_from = 0;  // frames already there when it resumed
  std::size_t check_frames = 0;  // frames in the check/ dataset beside it now (Design::check_frames)
  bool interrupted = false;      // stop() asked for an end before the design was done
  // Root-mean-square difference [gray levels] between the goal frame taken at the start and
  // the one after the return to the goal: a robot that lost a step or a scene that changed shows here.
  double goal_change = 0;
  double goal_change_at_resume = -1;  // the same for the goal placed again by the operator (−1: not resumed)
};

// Moves `cell`, which stands at the goal, through plan.design: one relative move to each pose
// (a straight segment between two poses of the box, so a path that interpolates linearly never
// leaves it), a frame at each, appended to labels.csv and synced before the next move. Returns
// to the goal at the end, on stop() and when a frame cannot be taken; after a move that failed
// the pose is unknown and no return is tried — the message says where the robot may be.
// Then the check frames (Design::check_frames) into folder/check the same way, resumable too.
// Frames' images must keep the size of the goal frame's. progress(done, total) after each frame;
// stop() is asked between frames. Throws DatasetError, OptionError or the cell's errors.
EIGENSKILL_EXPORT CollectReport collect(Cell& cell, const CollectPlan& plan, const std::string& folder,
                      const std::function<void(std::size_t, std::size_t)>& progress = {},
                      const std::function<bool()>& stop = {});

}  // namespace eigenskill
