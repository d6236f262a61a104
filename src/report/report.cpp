// `eigenskill report`: the C++ side writes data (eigenvalues, eigenimages, projections, control
// surfaces) and scripts/report.py (matplotlib) draws the figures and writes index.html.
#include "report.hpp"

#include <filesystem>
#include <fstream>

#include "common.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
std::string report_script() {
  for (const std::string& p : {std::string(EIGENSKILL_REPORT_SCRIPT), std::string(EIGENSKILL_INSTALLED_REPORT_SCRIPT)})
    if (fs::exists(p)) return p;
  throw std::runtime_error("report: scripts/report.py not found (looked in " + std::string(EIGENSKILL_REPORT_SCRIPT) + ")");
}

// Eigenvector a_i (or the mean) of an image block as a picture (Fig. 1c).
void write_eigenimage(const SkillModel& m, const Eigen::VectorXf& v, const std::string& path) {
  const auto& b = m.preprocessor().blocks()[0];
  ImageF img(b.width, b.height, b.channels);
  for (Eigen::Index i = 0; i < b.size; ++i) img.pixels[static_cast<std::size_t>(i)] = v[b.offset + i];
  write_image(path, to_8bit_scaled(img));
}

json export_model(const SkillModel& m, const fs::path& dir, const std::string& name) {
  fs::create_directories(dir);
  json j{{"name", name}, {"controller", to_string(m.controller().kind())}, {"outputs", m.output_columns()}};
  if (m.has_eigenspace()) {
    const auto& e = m.eigenspace();
    std::ofstream ev(dir / "eigenvalues.csv");
    ev << "index,eigenvalue,explained,cumulative\n";
    const auto r = e.explained_variance_ratio();
    double cum = 0;
    for (Eigen::Index i = 0; i < e.components(); ++i) {
      cum += r[i];
      ev << i + 1 << "," << e.eigenvalues()[i] << "," << r[i] << "," << cum << "\n";
    }
    j["total_variance"] = e.total_variance();
    if (!m.preprocessor().options().images.empty()) {
      write_eigenimage(m, e.mean(), (dir / "mean.png").string());
      json files = json::array();
      for (Eigen::Index i = 0; i < e.components(); ++i) {
        const std::string f = fmt::format("eigenvector_{}.png", i + 1);
        write_eigenimage(m, e.eigenvectors().col(i), (dir / f).string());
        files.push_back(f);
      }
      j["eigenimages"] = files;
    }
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
  // control vertices over the first two components and the control surface (Fig. 11)
  if (const auto* b = m.bspline(); b && b->inputs() >= 2) {
    std::ofstream cv(dir / "control_vertices.csv");
    cv << "i1,i2,p1,p2";
    for (const auto& o : m.output_columns()) cv << "," << o;
    cv << "\n";
    const auto& k1 = b->knots()[0];
    const auto& k2 = b->knots()[1];
    auto greville = [](const KnotVector& k, int i) {  // the abscissa of control vertex i
      double s = 0;
      for (int t = 1; t < k.order(); ++t) s += k.knots()[static_cast<std::size_t>(i + t)];
      return k.order() > 1 ? s / (k.order() - 1) : k.knots()[static_cast<std::size_t>(i)];
    };
    // vertices with the other components at their middle term
    Eigen::Index base = 0, stride = 1;
    std::vector<Eigen::Index> strides(static_cast<std::size_t>(b->inputs()));
    for (int j2 = b->inputs() - 1; j2 >= 0; --j2) {
      strides[static_cast<std::size_t>(j2)] = stride;
      if (j2 >= 2) base += (b->knots()[static_cast<std::size_t>(j2)].count() / 2) * stride;
      stride *= b->knots()[static_cast<std::size_t>(j2)].count();
    }
    for (int i1 = 0; i1 < k1.count(); ++i1)
      for (int i2 = 0; i2 < k2.count(); ++i2) {
        const Eigen::Index r = base + i1 * strides[0] + i2 * strides[1];
        cv << i1 << "," << i2 << "," << greville(k1, i1) << "," << greville(k2, i2);
        for (int o = 0; o < b->outputs(); ++o) cv << "," << b->control_vertices()(r, o);
        cv << "\n";
      }
    std::ofstream cs(dir / "control_surface.csv");
    cs << "p1,p2";
    for (const auto& o : m.output_columns()) cs << "," << o;
    cs << "\n";
    Eigen::VectorXd p = Eigen::VectorXd::Zero(b->inputs());
    for (int j2 = 2; j2 < b->inputs(); ++j2) p[j2] = P.col(j2).mean();
    Eigen::VectorXd y(b->outputs());
    for (int a = 0; a <= 40; ++a)
      for (int c = 0; c <= 40; ++c) {
        p[0] = k1.lower() + (k1.upper() - k1.lower()) * a / 40.0;
        p[1] = k2.lower() + (k2.upper() - k2.lower()) * c / 40.0;
        b->evaluate(p.data(), y.data());
        cs << p[0] << "," << p[1];
        for (int o = 0; o < b->outputs(); ++o) cs << "," << y[o];
        cs << "\n";
      }
    j["control_surface"] = true;
  }
  return j;
}
}  // namespace

int run_report(const ReportArgs& a) {
  if (a.models.empty() && a.experiments.empty()) throw UsageError("report: give --model and/or --experiments");
  fs::create_directories(a.out);
  json manifest{{"models", json::array()}, {"experiments", json::array()}};
  for (std::size_t i = 0; i < a.models.size(); ++i) {
    const SkillModel m = SkillModel::load(a.models[i]);
    const std::string name = fs::path(a.models[i]).stem().string();
    json mj = export_model(m, fs::path(a.out) / "data" / fmt::format("model{}_{}", i, name), name);
    mj["folder"] = fmt::format("data/model{}_{}", i, name);
    manifest["models"].push_back(mj);
  }
  for (const auto& e : a.experiments) {
    if (!fs::is_directory(e)) throw UsageError("report: experiments folder '" + e + "' not found");
    manifest["experiments"].push_back(fs::absolute(e).string());
  }
  std::ofstream(fs::path(a.out) / "data" / "manifest.json") << manifest.dump(2) << "\n";
  const std::string cmd = "/usr/bin/python3 '" + report_script() + "' '" + a.out + "'";
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error("report: the figure script failed (needs Debian's python3-matplotlib): " + cmd);
  fmt::print("report: {}\n", (fs::absolute(a.out) / "index.html").string());
  return 0;
}

}  // namespace eigenskill::cli
