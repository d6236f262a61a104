// 03 — grasp fine-positioning in the simulated cell (§4): record images around the goal, learn
// the skill, and let the loop correct a displaced gripper until the predicted correction is
// inside the tolerance; the hand camera's view at each correction step goes to one picture
// (Fig. 12 for the grasp).   usage: 03_grasp_servo [OUT.png]
#include <stdlib.h>  // mkdtemp

#include <cstdio>
#include <eigenskill/servo.hpp>
#include <eigenskill/sim.hpp>
#include <eigenskill/skill.hpp>
#include <filesystem>

using namespace eigenskill;

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "03_grasp_servo.png";
  // a private folder for the recorded data: two runs at once must not share one
  std::string data = (std::filesystem::temp_directory_path() / "eigenskill_example_03_XXXXXX").string();
  if (!mkdtemp(data.data())) {
    std::perror("03_grasp_servo: cannot create a temporary folder");
    return 2;
  }
  sim::ScenarioCell cell(sim::Scenario::grasp, {});
  sim::CollectOptions c;
  c.grid = {6, 6, 6};
  c.range_scale = 0.25;  // ±3.75 mm, ±5° around the goal: 1.5 mm, 2° apart
  std::printf("recorded %zu frames\n", sim::collect(cell, c, data).frames);
  SkillOptions o;
  o.eigenspace.components = 5;
  o.basis = {9, 7, 7, 5, 5};
  const SkillModel model = SkillModel::fit(Dataset::open(data), o);
  Eigen::VectorXd start(3);
  start << 3, -2.5, 4;  // mm, mm, degrees from the goal
  cell.set_displacement(start);
  ServoOptions so;
  so.tolerance = cell.spec().tolerance;
  so.keep_frames = true;
  const ServoSummary r = run_servo(model, cell, so, &cell);  // the cell's true error only scores the stop
  std::printf("%s after %d correction steps, true error at the stop %.2f mm, %.2f mm, %.2f deg\n",
              to_string(r.reason).c_str(), r.steps, r.true_error[0], r.true_error[1], r.true_error[2]);
  std::vector<Image8> frames;
  for (const auto& s : r.trace) frames.push_back(s.frame.images[0]);
  write_image(out, hstack(frames));
  std::printf("wrote %s\n", out.c_str());
  std::filesystem::remove_all(data);
  return r.converged() && r.truly_within(so.tolerance) ? 0 : 1;
}
