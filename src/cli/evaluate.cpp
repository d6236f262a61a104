// eigenskill evaluate: held-out RMS and max error per output.
#include "common.hpp"

namespace eigenskill::cli {
namespace {
struct EvaluateArgs {
  std::string model, data;
  bool json = false;
};

void run(const EvaluateArgs& a) {
  const SkillModel m = SkillModel::load(a.model);
  const Dataset data = Dataset::open(a.data);
  Progress bar("evaluate");
  const EvaluationSummary r = m.evaluate(data, bar.fn());
  bar.done();
  nlohmann::json j;
  j["frames"] = r.frames;
  for (std::size_t i = 0; i < r.outputs.size(); ++i)
    j["outputs"][r.outputs[i]] = {{"rms", r.rms[static_cast<Eigen::Index>(i)]},
                                  {"max", r.max_error[static_cast<Eigen::Index>(i)]},
                                  {"unit", m.output_units()[i]}};
  j["unfamiliar_fraction"] = r.frames ? static_cast<double>(r.unfamiliar) / r.frames : 0.0;
  j["outside_fraction"] = r.frames ? static_cast<double>(r.outside) / r.frames : 0.0;
  j["bad_frames"] = r.bad;
  if (a.json) {
    fmt::print("{}\n", util::json_text(j, 2));
    return;
  }
  fmt::print("{} frames of {}\n", r.frames, a.data);
  fmt::print("  {:<8} {:>10} {:>10}\n", "output", "RMS", "max");
  for (std::size_t i = 0; i < r.outputs.size(); ++i)
    fmt::print("  {:<8} {:>10.4g} {:>10.4g} {}\n", r.outputs[i], r.rms[static_cast<Eigen::Index>(i)],
               r.max_error[static_cast<Eigen::Index>(i)], m.output_units()[i]);
  fmt::print("  unfamiliar {:.1f}%, outside the trained region {:.1f}%, bad frames {}\n",
             100 * j["unfamiliar_fraction"].get<double>(), 100 * j["outside_fraction"].get<double>(), r.bad);
}
}  // namespace

void register_evaluate(CLI::App* s) {
  auto a = std::make_shared<EvaluateArgs>();
  s->add_option("--model", a->model, "model file")->required();
  s->add_option("--data", a->data, "dataset folder or CSV file")->required();
  s->add_flag("--json", a->json, "JSON output");
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
