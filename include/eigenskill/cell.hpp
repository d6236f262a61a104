// eigenskill/cell.hpp — the robot as the servo loop sees it (§3.3, Fig. 12): it can sense and
// move, and perhaps check the goal itself. That is all a real robot offers; a simulator also
// knows the true pose error, which is kept apart (GroundTruth) so it can only score a stop.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <optional>

#include "eigenskill/frame.hpp"

namespace eigenskill {

class EIGENSKILL_EXPORT Cell {
 public:
  virtual ~Cell() = default;
  // One sensor pattern at the current pose (the images and sensor values the model takes).
  virtual Frame sense() = 0;
  // A relative move by `correction`, in the model's output units; returns when the move is done.
  virtual void move(const Eigen::VectorXd& correction) = 0;
  // A check the robot can make itself that the goal is reached (hole, §5.4: the screw head rose
  // into the hole and the contact force vanished). nullopt: the cell has no such check.
  virtual std::optional<bool> confirm() { return std::nullopt; }
};

// What only a simulator knows: the true displacement from the goal, in the model's output units.
class EIGENSKILL_EXPORT GroundTruth {
 public:
  virtual ~GroundTruth() = default;
  virtual Eigen::VectorXd pose_error() const = 0;
};

}  // namespace eigenskill
