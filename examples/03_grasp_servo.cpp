// 03 — grasp fine-positioning in the simulated cell (§4): record images around the goal, learn
// the skill, and let the loop correct a displaced gripper; the hand camera's view at each
// correction step goes to one picture (Fig. 12 for the grasp).   usage: 03_grasp_servo [OUT.png]
#include <cstdio>
#include <eigenskill/servo.hpp>
#include <eigenskill/sim.hpp>
#include <eigenskill/skill.hpp>
#include <filesystem>

using namespace eigenskill;

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "03_grasp_servo.png";
  const auto data = (std::filesystem::temp_directory_path() / "eigenskill_example_03").string();
  sim::ScenarioCell cell(sim::Scenario::grasp, {});
  sim::CollectOptions c;
  c.grid = {5, 5, 5};
  std::printf("recorded %zu frames\n", sim::collect(cell, c, data));
  SkillOptions o;
  o.eigenspace.components = 5;
  o.basis = {9, 7, 7, 5, 5};
  const SkillModel model = SkillModel::fit(Dataset::open(data), o);
  Eigen::VectorXd start(3);
  start << 9, -7, 12;  // mm, mm, degrees from the goal
  cell.set_displacement(start);
  ServoOptions so;
  so.tolerance = cell.spec().tolerance;
  so.keep_frames = true;
  const ServoResult r = run_servo(model, cell, so);
  std::printf("%s after %d correction steps, final error %.2f mm, %.2f mm, %.2f deg\n", to_string(r.outcome).c_str(),
              r.steps, r.final_error[0], r.final_error[1], r.final_error[2]);
  const Image8& f0 = r.trace.front().frame.images[0];
  Image8 strip(static_cast<int>(r.trace.size() + 1) * (f0.width + 2), f0.height, 1, 255);
  auto paste = [&](const Image8& img, std::size_t k) {
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) strip.at(static_cast<int>(k) * (f0.width + 2) + x, y) = img.at(x, y);
  };
  for (std::size_t k = 0; k < r.trace.size(); ++k) paste(r.trace[k].frame.images[0], k);
  paste(cell.sense().images[0], r.trace.size());
  write_image(out, strip);
  std::printf("wrote %s\n", out.c_str());
  std::filesystem::remove_all(data);
  return r.success() ? 0 : 1;
}
