// eigenskill train: fit the cascade preprocess → eigenspace → controller on a dataset.
#include <algorithm>
#include <map>

#include "../util/files.hpp"
#include "common.hpp"

namespace eigenskill::cli {
namespace {
// Every option of SkillModel::fit, from the library's table (the same names and defaults as
// Python's SkillModel.fit): --components, --rate-decay, …
struct TrainArgs {
  std::string data, out, check;
  bool json_out = false;
  std::vector<std::pair<std::string, std::string>> given;  // (table name, text) as typed
  std::map<std::string, std::string> text;                 // storage CLI11 writes into
  std::map<std::string, bool> flags;
};

void add_options(CLI::App* s, TrainArgs& a) {
  s->add_option("--data", a.data, "dataset folder (labels.csv + images) or a numeric CSV file")->required();
  s->add_option("--out", a.out, "model file to write")->required();
  s->add_option("--check", a.check,
                "a dataset of frames at poses off the training design, never trained on: the validation RMS and the "
                "refusal rate are measured on it, so the model's figures hold between its training poses. Default: "
                "DATA/check when it exists (collect records it beside a grid); none: k-fold validation instead");
  for (const auto& o : skill_option_table()) {
    std::string flag = "--" + o.name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    if (o.name == "components") flag += ",-n";
    if (o.kind == "flag") {
      s->add_flag(flag, a.flags[o.name], o.help);
    } else {
      auto* opt = s->add_option(flag, a.text[o.name], o.help);
      if (!o.default_value.empty()) opt->default_str(o.default_value);
    }
  }
  s->add_flag("--json", a.json_out, "print the summary as JSON");
}

SkillOptions skill_options(const TrainArgs& a, const CLI::App* s) {
  SkillOptions o;
  for (const auto& info : skill_option_table()) {
    std::string flag = "--" + info.name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    if (s->count(flag) == 0) continue;
    set_skill_option(o, info.name, info.kind == "flag" ? "true" : a.text.at(info.name));
  }
  return o;
}

void run(const TrainArgs& a, const CLI::App* cmd) {
  const Dataset data = Dataset::open(a.data);
  // Refused before training, not after: a FIFO, device or folder, and any file that is not a model
  // (the training data, its images)
  SkillModel::check_save_target(a.out);
  Progress bar("train");
  const std::string check = a.check == "none" ? "" : a.check.empty() ? data.check_folder() : a.check;
  const SkillModel m = check.empty() ? SkillModel::fit(data, skill_options(a, cmd), bar.fn())
                                     : SkillModel::fit(data, Dataset::open(check), skill_options(a, cmd), bar.fn());
  bar.done();
  m.save(a.out);
  const auto& s = m.fit_summary();
  nlohmann::json j;
  j["model"] = a.out;
  j["frames"] = data.size();
  j["outputs"] = m.output_columns();
  j["units"] = m.output_units();
  j["controller"] = to_string(m.controller().kind());
  if (m.has_eigenspace()) {
    j["solver"] = m.eigenspace().solver();
    j["components"] = m.components();
    j["explained_variance"] = to_json(m.eigenspace().explained_variance_ratio().head(m.components()));
    j["novelty"] = nlohmann::json::parse(to_json(m.novelty()));
    j["pattern_size"] = m.eigenspace().dim();
  }
  j["fit"] = nlohmann::json::parse(to_json(s));
  j["scenarios"] = nlohmann::json::array();
  for (const auto& sc : m.scenarios())
    j["scenarios"].push_back({{"fraction", sc.fraction},
                              {"frames", sc.model->fit_summary().frames},
                              {"validation_rms", to_json(sc.model->fit_summary().validation_rms)}});
  if (s.flat_components > 0)
    fmt::print(stderr,
               "train: warning: {} of the controller's {} components carry no variance (eigenvalue <= {:g} of the "
               "first): the frames vary along fewer directions; try --components {}\n",
               s.flat_components, m.controller().inputs(), FitSummary::kFlatEigenvalue,
               std::max(1, m.controller().inputs() - s.flat_components));
  if (a.json_out) {
    fmt::print("{}\n", util::json_text(j, 2));
    return;
  }
  fmt::print("trained {} on {} frames → {}\n", to_string(m.controller().kind()), data.size(), a.out);
  if (m.has_eigenspace()) {
    fmt::print("  eigenspace: {} of {} values, {}; explained variance {:.1f}%\n", m.components(),
               m.eigenspace().dim(), s.eigenspace.brief(), 100 * m.explained_variance());
    const auto& nv = m.novelty();
    fmt::print("  novelty: {} eigenvectors, calibrated on {}; {:.2f}% of them refused\n", nv.components,
               nv.check_frames ? std::to_string(nv.check_frames) + " check frames (" + check + ")"
               : nv.folds      ? std::to_string(nv.folds) + "-fold held-out frames"
                               : "the training frames",
               100 * nv.false_refusal);
  }
  if (!s.candidates.empty()) {
    fmt::print("  auto: {} candidates by {}-fold validation error (Σ (RMS / output std)²):\n", s.candidates.size(),
               m.options().validation_folds);
    for (const auto& c : s.candidates)
      fmt::print("    {} {} EV, basis {:<16} score {:.4g}  validation RMS [{:.4g}]\n", c.chosen ? "→" : " ", c.components,
                 fmt::format("{}", fmt::join(c.basis, ",")), c.score,
                 fmt::join(c.validation_rms.data(), c.validation_rms.data() + c.validation_rms.size(), ", "));
  }
  fmt::print("  controller: {} — {}\n", to_string(s.controller.termination), s.controller.message);
  for (std::size_t i = 0; i < m.output_columns().size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const std::string unit = m.output_units()[i].empty() ? "" : " " + m.output_units()[i];
    fmt::print("  {:<6} training RMS {:.4g}{}", m.output_columns()[i], s.training_rms[k], unit);
    if (s.validation_rms.size())
      fmt::print(", {} RMS {:.4g}{} (expected on new frames)", s.validation_source(), s.validation_rms[k], unit);
    fmt::print("\n");
  }
  for (const auto& sc : m.scenarios()) {
    const auto& ss = sc.model->fit_summary();
    fmt::print("  local scenario {:.3g} (±[{:.3g}]): {} frames, validation RMS [{:.4g}]\n", sc.fraction,
               fmt::join(sc.half_width.data(), sc.half_width.data() + sc.half_width.size(), ", "), ss.frames,
               fmt::join(ss.validation_rms.data(), ss.validation_rms.data() + ss.validation_rms.size(), ", "));
  }
}
}  // namespace

void register_train(CLI::App* s) {
  auto a = std::make_shared<TrainArgs>();
  add_options(s, *a);
  s->callback([a, s] { run(*a, s); });
}

}  // namespace eigenskill::cli
