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
  j["unfamiliar_fraction"] = r.unfamiliar_fraction();
  j["outside_fraction"] = r.frames ? static_cast<double>(r.outside) / r.frames : 0.0;
  j["bad_frames"] = r.bad;
  // what the model states about itself, beside what these frames measured (issue 29): a stated
  // figure is a promise, and a gap says these frames are unlike the training frames or the model
  // is optimistic about itself
  std::vector<std::string> gaps;
  const auto& expected = m.fit_summary().validation_rms;
  for (std::size_t i = 0; i < r.outputs.size(); ++i) {
    if (expected.size() != static_cast<Eigen::Index>(r.outputs.size())) break;
    const double stated = expected[static_cast<Eigen::Index>(i)], got = r.rms[static_cast<Eigen::Index>(i)];
    j["outputs"][r.outputs[i]]["stated_rms"] = stated;
    if (got > 1.25 * stated)
      gaps.push_back(fmt::format("{} RMS {:.3g} {} is {:.0f}% above the stated {:.3g} (validation)", r.outputs[i], got,
                                 m.output_units()[i], 100 * (got / stated - 1), stated));
  }
  if (m.has_eigenspace()) {
    const double stated = m.novelty().false_refusal, got = j["unfamiliar_fraction"].get<double>();
    j["stated_false_refusal"] = stated;
    if (got > stated + 0.03)
      gaps.push_back(fmt::format("{:.1f}% of the frames refused as unfamiliar, the model states {:.1f}% for genuine frames",
                                 100 * got, 100 * stated));
  }
  j["gaps"] = gaps;
  if (a.json) {
    fmt::print("{}\n", util::json_text(j, 2));
    return;
  }
  fmt::print("{} frames of {}\n", r.frames, a.data);
  fmt::print("  {:<8} {:>10} {:>10}\n", "output", "RMS", "max");
  for (std::size_t i = 0; i < r.outputs.size(); ++i)
    fmt::print("  {:<8} {:>10.4g} {:>10.4g} {}\n", r.outputs[i], r.rms[static_cast<Eigen::Index>(i)],
               r.max_error[static_cast<Eigen::Index>(i)], m.output_units()[i]);
  fmt::print("  unfamiliar {:.1f}%{}, outside the trained region {:.1f}%, bad frames {}\n",
             100 * j["unfamiliar_fraction"].get<double>(),
             m.has_eigenspace() ? fmt::format(" (stated for genuine frames: {:.1f}%)", 100 * m.novelty().false_refusal) : "",
             100 * j["outside_fraction"].get<double>(), r.bad);
  for (const auto& g : gaps)
    fmt::print("  gap: {} — if these are genuine frames of the task, the model's figures are optimistic\n", g);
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
