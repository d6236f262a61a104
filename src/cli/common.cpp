#include "common.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "../util/text.hpp"

namespace eigenskill::cli {

bool& quiet() {
  static bool q = false;
  return q;
}

int& exit_code() {
  static int c = kExitOk;
  return c;
}

Progress::Progress(std::string label) : label_(std::move(label)), start_(std::chrono::steady_clock::now()) {
  enabled_ = !quiet() && isatty(STDERR_FILENO);
}

void Progress::update(std::size_t done, std::size_t total, const std::string& stage) {
  if (!enabled_ || total == 0) return;
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (t < 1.0 || (done != total && t - last_ < 0.1)) return;
  last_ = t;
  const int width = 30, fill = static_cast<int>(width * static_cast<double>(std::min(done, total)) / total);
  const double eta = done ? t * (static_cast<double>(total) / done - 1) : 0;
  std::fprintf(stderr, "\r%s %s [%s%s] %zu/%zu %.0fs left   ", label_.c_str(), stage.c_str(),
               std::string(static_cast<std::size_t>(fill), '#').c_str(),
               std::string(static_cast<std::size_t>(width - fill), '.').c_str(), done, total, eta);
  shown_ = true;
}

void Progress::done() {
  if (shown_) std::fprintf(stderr, "\r%*s\r", 110, "");
  shown_ = false;
}

std::vector<std::string> split_names(const std::string& s) {
  std::vector<std::string> out;
  for (auto& item : util::split(s))
    if (!item.empty()) out.push_back(std::move(item));
  return out;
}

std::vector<double> split_numbers(const std::string& s, const std::string& flag) {
  std::vector<double> out;
  for (const auto& item : split_names(s)) {
    double v = 0;
    if (!util::parse_double(item, v) || !std::isfinite(v))
      throw UsageError(flag + ": '" + item + "' is not a finite number (expected a comma-separated list)");
    out.push_back(v);
  }
  return out;
}

std::vector<int> split_ints(const std::string& s, const std::string& flag) {
  std::vector<int> out;
  for (const auto& item : split_names(s)) {
    int v = 0;
    if (!util::parse_int(item, v)) throw UsageError(flag + ": '" + item + "' is not a whole number (expected e.g. 11,7,7)");
    out.push_back(v);
  }
  return out;
}

Eigen::VectorXd parse_vector(const std::string& s, Eigen::Index n, const std::string& flag) {
  const auto v = split_numbers(s, flag);
  if (static_cast<Eigen::Index>(v.size()) != n)
    throw UsageError(flag + " needs " + std::to_string(n) + " values, got " + std::to_string(v.size()));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), n);
}

nlohmann::ordered_json refusal_json(const SkillModel& m, PatternStatus status, const std::string& reason) {
  Prediction p = m.make_prediction();
  p.status = PredictStatus::bad_input;
  p.pattern = status;
  nlohmann::ordered_json j = prediction_json(m, p);
  j["reason"] = reason;
  return j;
}

bool refused(PredictStatus s) { return s == PredictStatus::unfamiliar_pattern || s == PredictStatus::bad_input; }

nlohmann::ordered_json prediction_json(const SkillModel& m, const Prediction& p) {
  nlohmann::ordered_json j;
  j["status"] = to_string(p.status);
  if (p.status == PredictStatus::bad_input) j["reason"] = to_string(p.pattern);
  j["action"] = nlohmann::ordered_json::object();
  for (std::size_t o = 0; o < m.output_columns().size(); ++o)
    j["action"][m.output_columns()[o]] = p.status == PredictStatus::bad_input
                                             ? nlohmann::ordered_json(nullptr)
                                             : nlohmann::ordered_json(p.action[static_cast<Eigen::Index>(o)]);
  j["components"] = std::vector<double>(p.components.data(), p.components.data() + p.components.size());
  if (m.has_eigenspace()) {  // the novelty tests: value and threshold of each (docs/novelty.md)
    const auto& nv = m.novelty();
    j["residual"] = p.residual;
    j["residual_threshold"] = nv.residual_threshold;
    j["distance"] = p.distance;
    j["distance_threshold"] = nv.distance_threshold;
    if (p.status == PredictStatus::unfamiliar_pattern) j["refused_by"] = to_string(p.refused_by);
  }
  std::vector<int> outside;
  for (int b = 0; b < 32; ++b)
    if (p.outside_mask >> b & 1u) outside.push_back(b);
  j["outside"] = outside;  // components outside the trained region (clamped)
  if (!m.scenarios().empty()) j["scenario"] = p.scenario;  // the local scenario that answered (0: whole range)
  return j;
}

std::string flag_for(const std::string& field) {
  static const std::map<std::string, std::string> flags = {
      {"EigenspaceOptions.components", "--components"}, {"EigenspaceOptions.solver", "--solver"},
      {"EigenspaceOptions.power_iterations", "--power-iterations"}, {"EigenspaceOptions.gha_epochs", "--gha-epochs"},
      {"SkillOptions.basis", "--basis"}, {"SkillOptions.order", "--order"}, {"SkillOptions.controller", "--controller"},
      {"SkillOptions.inputs", "--inputs"}, {"SkillOptions.outputs", "--outputs"},
      {"SkillOptions.knot_margin", "--knot-margin"}, {"SkillOptions.knn_neighbours", "--neighbours"},
      {"SkillOptions.domain", "--domain"}, {"SkillOptions.auto_select", "--auto"}, {"CellOptions.dof", "--dof"},
      {"CellOptions.range", "--range"}, {"GraspOptions.stop_fraction", "--stop-fraction"},
      {"SkillOptions.unfamiliar_factor", "--unfamiliar-factor"}, {"SkillOptions.validation_folds", "--folds"},
      {"TrainingOptions.method", "--fit"}, {"TrainingOptions.epochs", "--epochs"}, {"TrainingOptions.rate", "--rate"},
      {"TrainingOptions.rate_decay", "--rate-decay"}, {"TrainingOptions.smoothness", "--smoothness"},
      {"TrainingOptions.knot_passes", "--knot-passes"}, {"TrainingOptions.max_flops", "--max-flops"},
      {"PreprocessOptions.c", "--c"},
      {"ImageModality.filter", "--filter"}, {"ImageModality.roi", "--roi"}, {"roi", "--roi"},
      {"NumericModality.weight", "--input-weight"}, {"ImageModality.weight", "--image-weight"},
      {"Design.grid", "--grid"}, {"Design.samples", "--samples"}, {"Design.kind", "--design"},
      {"Design.range_scale", "--range-scale"}, {"CollectPlan.range", "--range"}, {"CollectPlan.resume", "--resume"},
      {"dof", "--dof"}, {"CellOptions.camera_noise", "--noise"},
      {"CellOptions.light_jitter", "--light-jitter"}, {"CellOptions.actuation_noise", "--actuation-noise"},
      {"CellOptions.screw_turn", "--screw-turn"}, {"scenario", "--scenario"}, {"displacement", "--displacement"},
      {"ServoOptions.tolerance", "--tolerance"}, {"ServoOptions.max_steps", "--max-steps"},
      {"ServoOptions.gain", "--gain"}, {"Fig3Options.basis", "--basis"}, {"Fig3Options.epochs", "--epochs"},
      {"Table1Options.trials", "--trials"}, {"GraspOptions.trials", "--trials"},
      {"ReportOptions.models", "--model"}, {"ReportOptions.holdout", "--holdout"}};
  const auto it = flags.find(field);
  if (it != flags.end()) return it->second;
  for (const auto& o : skill_option_table())  // a SkillOptions name: the train flag of that name
    if (o.name == field) {
      std::string flag = "--" + field;
      std::replace(flag.begin(), flag.end(), '_', '-');
      return flag;
    }
  return {};
}

}  // namespace eigenskill::cli
