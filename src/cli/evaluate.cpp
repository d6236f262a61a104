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
  for (std::size_t i = 0; i < r.outputs.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    j["outputs"][r.outputs[i]] = {{"rms", r.rms[k]},
                                  {"rms_interval", {r.rms_low[k], r.rms_high[k]}},
                                  {"max", r.max_error[k]},
                                  {"unit", m.output_units()[i]}};
  }
  j["unfamiliar_fraction"] = r.unfamiliar_fraction();
  j["outside_fraction"] = r.frames ? static_cast<double>(r.outside) / r.frames : 0.0;
  j["bad_frames"] = r.bad;
  // what the model states about itself, beside what these frames measured (issue 29): a stated
  // figure is a promise, and a gap says these frames are unlike the training frames or the model
  // is optimistic about itself. A gap is a measured figure more than 25% above the stated RMS (3
  // points above the stated refusal rate) beyond what these frames can tell: even the low end of
  // its 90% interval is. (Judged by the figure alone, 100 random poses of the 4-axis grasp cell
  // measured 1.33x its stated dy RMS, a gap, where 800 measured 1.06x.)
  std::vector<std::string> gaps;
  const auto& expected = m.fit_summary().validation_rms;
  for (std::size_t i = 0; i < r.outputs.size(); ++i) {
    if (expected.size() != static_cast<Eigen::Index>(r.outputs.size())) break;
    const auto k = static_cast<Eigen::Index>(i);
    const double stated = expected[k], got = r.rms[k];
    j["outputs"][r.outputs[i]]["stated_rms"] = stated;
    if (r.rms_low[k] > 1.25 * stated)
      gaps.push_back(fmt::format("{} RMS {:.3g} {} is {:.0f}% above the stated {:.3g} (validation), and at least {:.0f}% at 90% "
                                 "over these frames",
                                 r.outputs[i], got, m.output_units()[i], 100 * (got / stated - 1), stated,
                                 100 * (r.rms_low[k] / stated - 1)));
  }
  if (m.has_eigenspace()) {
    const double stated = m.novelty().false_refusal, got = j["unfamiliar_fraction"].get<double>();
    j["stated_false_refusal"] = stated;
    // Wilson's score interval, 90%: its low end
    const double n = static_cast<double>(std::max<std::size_t>(r.frames, 1)), z = 1.645;
    const double low = (got + z * z / (2 * n) - z * std::sqrt(got * (1 - got) / n + z * z / (4 * n * n))) / (1 + z * z / n);
    if (low > stated + 0.03)
      gaps.push_back(fmt::format("{:.1f}% of the frames refused as unfamiliar (at least {:.1f}% at 90%), the model states {:.1f}% "
                                 "for genuine frames",
                                 100 * got, 100 * low, 100 * stated));
  }
  j["gaps"] = gaps;
  if (a.json) {
    fmt::print("{}\n", util::json_text(j, 2));
    return;
  }
  fmt::print("{} frames of {}\n", r.frames, a.data);
  fmt::print("  {:<8} {:>10} {:>10}   {:<21} {}\n", "output", "RMS", "max", "RMS 90% interval", "stated");
  for (std::size_t i = 0; i < r.outputs.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    fmt::print("  {:<8} {:>10.4g} {:>10.4g}   {:<21} {} {}\n", r.outputs[i], r.rms[k], r.max_error[k],
               fmt::format("{:.4g}–{:.4g}", r.rms_low[k], r.rms_high[k]),
               expected.size() == static_cast<Eigen::Index>(r.outputs.size()) ? fmt::format("{:.4g}", expected[k]) : "–",
               m.output_units()[i]);
  }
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
