// The report (eigenskill/report.hpp): the C++ side writes what the figures need (CSV, JSON, PNG
// eigenimages) and scripts/report.py (matplotlib) draws them and writes index.html.
#include "eigenskill/report.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eigenskill/skill.hpp"
#include "../util/json_text.hpp"

extern char** environ;

namespace eigenskill::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

std::string report_script(const std::string& given) {
  if (!given.empty()) {
    if (!fs::exists(given)) throw OptionError("ReportOptions.script", "'" + given + "' not found");
    return given;
  }
  for (const std::string& p : {std::string(EIGENSKILL_REPORT_SCRIPT), std::string(EIGENSKILL_INSTALLED_REPORT_SCRIPT)})
    if (fs::exists(p)) return p;
  throw Error("report: scripts/report.py not found (looked in " + std::string(EIGENSKILL_REPORT_SCRIPT) + " and " +
              EIGENSKILL_INSTALLED_REPORT_SCRIPT + ")");
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw Error("report: cannot write " + path.string());
}

// Eigenvector a_i (or the mean) of the first image block as a picture (Fig. 1c).
void write_eigenimage(const SkillModel& m, const Eigen::VectorXf& v, const fs::path& path) {
  const auto& b = m.preprocessor().blocks()[0];
  ImageF img(b.width, b.height, b.channels);
  for (Eigen::Index i = 0; i < b.size; ++i) img.pixels[static_cast<std::size_t>(i)] = v[b.offset + i];
  write_image(path.string(), to_8bit_scaled(img));
}

// The term of input j whose Greville abscissa lies nearest x: where a slice through the rule
// grid holds that input.
int nearest_term(const KnotVector& k, double x) {
  int best = 0;
  for (int i = 1; i < k.count(); ++i)
    if (std::abs(k.greville(i) - x) < std::abs(k.greville(best) - x)) best = i;
  return best;
}

// Control vertices over (p1, p2) and the control surface for every output (Fig. 11); the other
// components are held at the term nearest their training mean.
void export_control(const SkillModel& m, const BsplineController& b, const fs::path& dir, json& j) {
  const Eigen::MatrixXd& P = m.training_projections();
  std::vector<int> held_terms(static_cast<std::size_t>(b.inputs()), 0);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(b.inputs());
  json held = json::object();
  for (int c = 2; c < b.inputs(); ++c) {
    const auto& k = b.knots()[static_cast<std::size_t>(c)];
    held_terms[static_cast<std::size_t>(c)] = nearest_term(k, P.col(c).mean());
    p[c] = k.greville(held_terms[static_cast<std::size_t>(c)]);
    held["p" + std::to_string(c + 1)] = p[c];
  }
  j["held"] = held;
  std::ofstream cv(dir / "control_vertices.csv");
  cv << "i1,i2,p1,p2";
  for (const auto& o : m.output_columns()) cv << "," << o;
  cv << "\n";
  const auto& k1 = b.knots()[0];
  const auto& k2 = b.knots()[1];
  for (int i1 = 0; i1 < k1.count(); ++i1)
    for (int i2 = 0; i2 < k2.count(); ++i2) {
      held_terms[0] = i1;
      held_terms[1] = i2;
      const Eigen::Index r = b.rule_index(held_terms);
      cv << i1 << "," << i2 << "," << k1.greville(i1) << "," << k2.greville(i2);
      for (int o = 0; o < b.outputs(); ++o) cv << "," << b.control_vertices()(r, o);
      cv << "\n";
    }
  std::ofstream cs(dir / "control_surface.csv");
  cs << "p1,p2";
  for (const auto& o : m.output_columns()) cs << "," << o;
  cs << "\n";
  Eigen::VectorXd y(b.outputs());
  for (int a = 0; a <= 40; ++a)
    for (int c = 0; c <= 40; ++c) {
      p[0] = k1.lower() + (k1.upper() - k1.lower()) * a / 40.0;
      p[1] = k2.lower() + (k2.upper() - k2.lower()) * c / 40.0;
      b.evaluate(p.data(), y.data());
      cs << p[0] << "," << p[1];
      for (int o = 0; o < b.outputs(); ++o) cs << "," << y[o];
      cs << "\n";
    }
  if (!cv || !cs) throw Error("report: cannot write the control surface in " + dir.string());
}

json export_model(const SkillModel& m, const std::string& file, const std::string& label, const fs::path& dir,
                  const std::string& holdout) {
  fs::create_directories(dir);
  const auto& s = m.fit_summary();
  json j{{"name", fs::path(file).stem().string()},
         {"label", label},
         {"file", file},
         {"controller", to_string(m.controller().kind())},
         {"outputs", m.output_columns()},
         {"units", m.output_units()},
         {"inputs", m.input_columns()},
         {"frames", s.frames ? s.frames : static_cast<std::size_t>(m.training_projections().rows())},
         {"components", m.has_eigenspace() ? m.components() : 0},
         {"fit", json::parse(to_json(s))}};
  if (m.has_eigenspace()) {
    const auto& e = m.eigenspace();
    j["dim"] = e.dim();
    j["solver"] = e.summary().brief();
    j["explained_variance"] = m.explained_variance();
    const auto& nv = m.novelty();
    j["novelty"] = json::parse(to_json(nv));
    if (nv.held_out.rows()) {  // the calibration: each training frame's novelty distances when held out
      std::ofstream nc(dir / "novelty_held_out.csv");
      nc << "residual,distance\n";
      for (Eigen::Index i = 0; i < nv.held_out.rows(); ++i) nc << nv.held_out(i, 0) << "," << nv.held_out(i, 1) << "\n";
    }
    std::ofstream ev(dir / "spectrum.csv");
    ev << "index,eigenvalue,explained,cumulative,kept\n";  // kept: 1 controller, 2 novelty tests only
    const Eigen::VectorXd cum = e.cumulative_explained_variance();
    for (Eigen::Index i = 0; i < e.spectrum().size(); ++i)
      ev << i + 1 << "," << e.spectrum()[i] << "," << e.spectrum()[i] / std::max(e.total_variance(), 1e-300) << ","
         << cum[i] << "," << (i < m.components() ? 1 : i < e.components() ? 2 : 0) << "\n";
    if (!m.preprocessor().options().images.empty()) {
      write_eigenimage(m, e.mean(), dir / "mean.png");
      json files = json::array();
      for (Eigen::Index i = 0; i < m.components(); ++i) {
        const std::string f = "eigenvector_" + std::to_string(i + 1) + ".png";
        write_eigenimage(m, e.eigenvectors().col(i), dir / f);
        files.push_back(f);
      }
      j["eigenimages"] = files;
    }
  }
  if (const auto* b = m.bspline()) {
    j["grid"] = grid_text(b->knots());
    j["rules"] = b->rules();
    if (b->inputs() >= 2) export_control(m, *b, dir, j);
  }
  // projections and labels of the training patterns (Fig. 10b/d)
  const auto& P = m.training_projections();
  const auto& Y = m.training_outputs();
  std::ofstream pc(dir / "projections.csv");
  for (Eigen::Index c = 0; c < P.cols(); ++c) pc << (c ? "," : "") << "p" << c + 1;
  for (const auto& o : m.output_columns()) pc << "," << o;
  pc << "\n";
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    for (Eigen::Index c = 0; c < P.cols(); ++c) pc << (c ? "," : "") << P(i, c);
    for (Eigen::Index c = 0; c < Y.cols(); ++c) pc << "," << Y(i, c);
    pc << "\n";
  }
  if (!pc) throw Error("report: cannot write " + (dir / "projections.csv").string());
  j["scenarios"] = json::array();
  for (const auto& sc : m.scenarios()) {
    const auto& ss = sc.model->fit_summary();
    j["scenarios"].push_back({{"fraction", sc.fraction},
                              {"half_width", vec(sc.half_width)},
                              {"frames", ss.frames},
                              {"training_rms", vec(ss.training_rms)},
                              {"validation_rms", vec(ss.validation_rms)}});
  }
  if (!holdout.empty()) {
    const EvaluationSummary h = m.evaluate(Dataset::open(holdout));
    j["holdout"] = {{"data", holdout},
                    {"frames", h.frames},
                    {"rms", vec(h.rms)},
                    {"max", vec(h.max_error)},
                    {"unfamiliar_fraction", h.unfamiliar_fraction()},
                    {"outside_fraction", h.frames ? static_cast<double>(h.outside) / h.frames : 0.0}};
  }
  return j;
}

// The result files an experiment folder may hold; a folder with none is refused.
std::vector<std::string> results_in(const std::string& folder) {
  std::vector<std::string> kinds;
  for (const char* f : {"fig3.json", "table1.json", "grasp.json", "dof.json", "novelty.json", "servo.json"})
    if (fs::exists(fs::path(folder) / f)) kinds.emplace_back(f);
  return kinds;
}

void run_script(const std::string& script, const std::string& out) {
  std::vector<std::string> args = {"/usr/bin/python3", script, out};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
    throw Error("report: cannot start /usr/bin/python3 (install Debian's python3-matplotlib)");
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw Error("report: the figure script failed (it needs Debian's python3-matplotlib): /usr/bin/python3 " + script + " " + out);
}
}  // namespace

std::optional<OptionError> ReportOptions::check() const {
  if (out.empty()) return OptionError("ReportOptions.out", "give the report folder");
  if (models.empty() && experiments.empty()) return OptionError("ReportOptions.models", "give model files and/or experiment folders");
  if (!holdout.empty() && models.empty()) return OptionError("ReportOptions.holdout", "a held-out dataset needs a model");
  return std::nullopt;
}

std::string write_report(const ReportOptions& o) {
  if (auto bad = o.check()) throw *bad;
  json manifest{{"models", json::array()}, {"experiments", json::array()}};
  for (const auto& e : o.experiments) {  // check every input before writing anything
    if (!fs::is_directory(e)) throw Error("report: experiment folder '" + e + "' not found");
    const auto kinds = results_in(e);
    if (kinds.empty())
      throw Error("report: '" + e + "' holds no results (fig3.json, table1.json, grasp.json, dof.json, novelty.json or servo.json); give a folder "
                  "written by 'experiment … --out' or 'servo --trace'");
    manifest["experiments"].push_back({{"folder", fs::absolute(e).string()}, {"results", kinds}});
  }
  std::vector<SkillModel> models;
  for (const auto& f : o.models) models.push_back(SkillModel::load(f));
  const std::string script = report_script(o.script);
  fs::create_directories(fs::path(o.out) / "data");
  for (std::size_t i = 0; i < models.size(); ++i) {
    // unique per model, whatever the file names: model0_hole, model1_hole, ...
    const std::string label = "model" + std::to_string(i) + "_" + fs::path(o.models[i]).stem().string();
    json mj = export_model(models[i], o.models[i], label, fs::path(o.out) / "data" / label, o.holdout);
    mj["folder"] = "data/" + label;
    manifest["models"].push_back(mj);
  }
  write_text(fs::path(o.out) / "data" / "manifest.json", util::json_text(manifest, 2) + "\n");
  run_script(script, o.out);
  return (fs::absolute(o.out) / "index.html").string();
}

}  // namespace eigenskill::report
