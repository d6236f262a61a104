// Internal to the command: a robot behind a line protocol (docs/robot-adapter.md). eigenskill
// runs the user's program CMD and asks it to sense and to move; that is all the servo loop needs.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "eigenskill/cell.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill::cli {

// The program runs in a process group of its own: on a timeout, an error, SIGINT or SIGTERM the
// whole group gets SIGTERM, then SIGKILL after a grace period — it never outlives the session.
// Every write has the same deadline as a read, and a failed write ends the session.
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
  // Why the last sensed frame is bad_input when its image was not the model's size ("" otherwise).
  const std::string& last_refusal() const { return last_refusal_; }

 private:
  std::string ask(const std::string& request) const;  // one line out, one line back; throws Error
  void send(const std::string& line, double seconds) const;  // throws Error past the deadline or when the pipe broke
  [[noreturn]] void fail(const std::string& why) const;
  void stop() noexcept;  // ends the program and its whole process group
  const SkillModel& model_;
  pid_t pid_ = -1;
  int to_ = -1, from_ = -1;
  mutable std::string buffer_;
  std::string last_refusal_;
  double timeout_ = 30;
  bool confirm_ = false, truth_ = false;
  std::size_t outputs_ = 0, images_ = 0;
  std::string command_;
};

}  // namespace eigenskill::cli
