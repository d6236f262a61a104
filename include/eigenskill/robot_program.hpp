// eigenskill/robot_program.hpp — a robot behind the line protocol of docs/robot-adapter.md: the
// user's program CMD is started and asked to sense and to move, which is all the servo loop
// (servo.hpp) and a collection (collect.hpp) need. `eigenskill collect|servo --robot CMD` use it;
// so can any C++ or Python program.
#pragma once

#include "eigenskill/export.hpp"

#include <signal.h>
#include <sys/types.h>

#include <string>
#include <vector>

#include "eigenskill/cell.hpp"
#include "eigenskill/image.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill {

// What eigenskill tells the program in its hello (protocol 2): the session's kind, the axes it
// moves and, in a servo session, what the model takes.
struct EIGENSKILL_EXPORT RobotGreeting {
  std::string mode = "servo";  // servo | collect
  std::vector<std::string> outputs, units, inputs;
  std::size_t images = 0;
};

// The program runs in a process group of its own: on a timeout, an error, SIGINT or SIGTERM the
// whole group gets SIGTERM, then SIGKILL after a grace period — it never outlives the session.
// Every write has the same deadline as a read, and a failed write ends the session. After a
// timeout, a lost pipe or an interrupt in the middle of an exchange the line is out of step: every
// later request fails at once (an answer `error …` leaves it in step).
class EIGENSKILL_EXPORT RobotProgram final : public Cell, public GroundTruth {
 public:
  static constexpr int kProtocol = 2;
  // Starts `/bin/sh -c command` and greets it with the model's outputs, units and inputs.
  RobotProgram(const std::string& command, const SkillModel& model, double timeout_seconds);
  // A collect session: the program states the images and inputs it senses in its hello answer.
  RobotProgram(const std::string& command, const RobotGreeting& greeting, double timeout_seconds);
  ~RobotProgram() override;
  RobotProgram(const RobotProgram&) = delete;
  RobotProgram& operator=(const RobotProgram&) = delete;

  void close() noexcept { stop(); }  // quit, then the group's grace period (the destructor does it too)
  void start(int trial);  // the robot sets up a trial ("start N" → "ok")
  void goal();            // protocol 2: the robot stands at the goal ("goal" → "ok"; a real robot may wait for the operator)
  Frame sense() override;
  void move(const Eigen::VectorXd& correction) override;
  std::optional<bool> confirm() override;
  Eigen::VectorXd pose_error() const override;
  bool knows_truth() const { return truth_; }
  // Why the last sensed frame is bad_input when its image was not the model's size ("" otherwise).
  const std::string& last_refusal() const { return last_refusal_; }
  int version() const { return version_; }  // the protocol the program speaks (1 when its hello names none)
  // collect: what the program said it senses (images=K inputs=a,b input_units=u,v).
  std::size_t images() const { return images_; }
  const std::vector<std::string>& inputs() const { return inputs_; }
  const std::vector<std::string>& input_units() const { return input_units_; }
  // Collect sessions end gracefully: the first SIGINT/SIGTERM lets the exchange under way finish
  // and is reported here (the caller stops between frames and returns to the goal); a second one
  // ends the session at once.
  static bool interrupted();

 private:
  void greet(const RobotGreeting& g);
  std::string ask(const std::string& request) const;  // one line out, one line back; throws Error
  [[noreturn]] void lost(const std::string& why) const;  // fail, and mark the line out of step
  void send(const std::string& line, double seconds) const;  // throws Error past the deadline or when the pipe broke
  [[noreturn]] void fail(const std::string& why) const;
  void stop() noexcept;  // ends the program and its whole process group
  const SkillModel* model_ = nullptr;  // servo: images are checked against it; collect: against the first frame's
  pid_t pid_ = -1;
  int to_ = -1, from_ = -1;
  mutable std::string buffer_;
  std::string last_refusal_;
  double timeout_ = 30;
  bool confirm_ = false, truth_ = false, graceful_ = false;
  mutable bool broken_ = false;
  int version_ = 1;
  std::size_t outputs_ = 0, images_ = 0;
  std::vector<std::string> inputs_, input_units_;
  std::vector<ImageShape> shapes_;  // collect: the first frame's image shapes
  struct sigaction saved_int_{}, saved_term_{};  // the caller's handlers (Python's KeyboardInterrupt), put back by stop()
  bool handlers_ = false;
  std::string command_;
};

}  // namespace eigenskill
