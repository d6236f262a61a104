// Internal to the command: a robot behind a line protocol (docs/robot-adapter.md). eigenskill
// runs the user's program CMD and asks it to sense and to move; that is all the servo loop needs.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "eigenskill/cell.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill::cli {

class RobotAdapter final : public Cell, public GroundTruth {
 public:
  // Starts `/bin/sh -c command` and greets it with the model's outputs, units and inputs.
  RobotAdapter(const std::string& command, const SkillModel& model, double timeout_seconds);
  ~RobotAdapter() override;
  RobotAdapter(const RobotAdapter&) = delete;
  RobotAdapter& operator=(const RobotAdapter&) = delete;

  void start(int trial);  // the robot sets up a trial ("start N" → "ok")
  Frame sense() override;
  void move(const Eigen::VectorXd& correction) override;
  std::optional<bool> confirm() override;
  Eigen::VectorXd pose_error() const override;
  bool knows_truth() const { return truth_; }

 private:
  std::string ask(const std::string& request) const;  // one line out, one line back; throws Error
  pid_t pid_ = -1;
  int to_ = -1, from_ = -1;
  mutable std::string buffer_;
  double timeout_ = 30;
  bool confirm_ = false, truth_ = false;
  std::size_t outputs_ = 0, images_ = 0;
  std::string command_;
};

}  // namespace eigenskill::cli
