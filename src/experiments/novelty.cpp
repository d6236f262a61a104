// The novelty experiment (docs/novelty.md): a model trained on the scenario's grid is shown
// genuine held-out frames (random poses within the range, camera noise and light jitter) and
// frames no training frame resembles — the scene changed (the wrong part at the goal, the part
// missing, another colour) or the camera's view spoilt (covered, overexposed, uniform gray,
// mirrored, inverted, noise). Reported: the refusal rate of each class at the model's thresholds
// and over a range of threshold scales (the trade-off), and closed loops in the changed scenes,
// none of which may move on a refused frame.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "eigenskill/experiments.hpp"
#include "workspace.hpp"

namespace eigenskill::experiments {
namespace {

// An exact edit of the built-in scene: `find` must occur (the scene and its variants cannot drift
// apart silently); from `find` through `until` (when given) is replaced.
struct SceneEdit {
  std::string find, until, replace;
};

struct SceneClass {
  const char* name;
  const char* description;
  std::vector<SceneEdit> edits;
};

std::vector<SceneClass> scene_classes(sim::Scenario s) {
  if (s == sim::Scenario::grasp) {
    const std::string cube = "<body name=\"cube\" pos=\"0 0 0.015\">";
    return {
        {"wrong part", "a Baufix bolt head lies at the goal instead of the cube",
         {{cube, "</body>",
           cube + "<geom type=\"cylinder\" size=\"0.011 0.015\" material=\"screw\"/>"
                  "<geom type=\"box\" size=\"0.012 0.002 0.0003\" pos=\"0 0 0.0152\" material=\"hole\" contype=\"0\" "
                  "conaffinity=\"0\"/></body>"}}},
        {"empty table", "the cube is missing", {{cube, "</body>", ""}}},
        {"other colour", "a yellow cube instead of the red one",
         {{"<material name=\"cube\" rgba=\"0.85 0.12 0.1 1\"/>", "", "<material name=\"cube\" rgba=\"0.95 0.8 0.1 1\"/>"}}},
    };
  }
  const std::string site = "<site name=\"screw_ft\" pos=\"0 0 -0.01\" size=\"0.002\" rgba=\"0 0 0 0\"/>";
  const SceneEdit hide_screw = {"<material name=\"screw\" rgba=\"0.95 0.45 0.08 1\"/>", "",
                                "<material name=\"screw\" rgba=\"0.95 0.45 0.08 0\"/>"};
  const SceneEdit hide_slot = {"<material name=\"slot\" rgba=\"0.25 0.08 0.02 1\"/>", "",
                               "<material name=\"slot\" rgba=\"0.25 0.08 0.02 0\"/>"};
  return {
      {"wrong part", "the second gripper holds a Baufix cube instead of the screw",
       {hide_screw, hide_slot,
        {site, "",
         site + "<geom type=\"box\" size=\"0.015 0.015 0.015\" pos=\"0 0 -0.0142\" rgba=\"0.85 0.12 0.1 1\" contype=\"0\" "
                "conaffinity=\"0\" mass=\"0.001\"/><geom type=\"cylinder\" size=\"0.0045 0.0002\" pos=\"0 0 0.0010\" "
                "rgba=\"0.05 0.02 0.02 1\" contype=\"0\" conaffinity=\"0\" mass=\"0\"/>"}}},
      {"empty gripper", "the screw is missing from the second gripper", {hide_screw, hide_slot}},
      {"other colour", "a blue screw instead of the orange one",
       {{"<material name=\"screw\" rgba=\"0.95 0.45 0.08 1\"/>", "", "<material name=\"screw\" rgba=\"0.1 0.25 0.85 1\"/>"}}},
  };
}

std::string edited_scene(sim::Scenario s, const SceneClass& c, const std::string& path) {
  std::ifstream in(sim::builtin_scene(s));
  std::stringstream buf;
  buf << in.rdbuf();
  std::string xml = buf.str();
  if (xml.empty()) throw Error("experiment novelty: cannot read the built-in scene " + sim::builtin_scene(s));
  for (const auto& e : c.edits) {
    const auto at = xml.find(e.find);
    if (at == std::string::npos) throw Error("experiment novelty: the built-in scene has no '" + e.find + "' to edit");
    auto end = at + e.find.size();
    if (!e.until.empty()) {
      end = xml.find(e.until, end);
      if (end == std::string::npos) throw Error("experiment novelty: no '" + e.until + "' after '" + e.find + "'");
      end += e.until.size();
    }
    xml.replace(at, end - at, e.replace);
  }
  std::ofstream out(path);
  out << xml;
  if (!out) throw Error("experiment novelty: cannot write " + path);
  return path;
}

// The camera's view spoilt: what a covered, blinded or broken camera, or a mirrored mounting, shows.
struct Spoil {
  const char* name;
  const char* description;
};
constexpr Spoil kSpoils[] = {{"dark", "the camera covered: black with sensor noise"},
                             {"overexposed", "3 × the brightness + 80 gray levels, clipped"},
                             {"uniform gray", "every pixel 128"},
                             {"flipped", "the genuine frame mirrored left to right"},
                             {"inverted", "the genuine frame's negative"},
                             {"noise", "uniform random pixels"}};

Image8 spoil(const Image8& g, int kind, std::mt19937_64& rng) {
  Image8 out = g;
  std::normal_distribution<double> dark(4, 2);
  std::uniform_int_distribution<int> any(0, 255);
  const auto clip = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      for (int c = 0; c < g.channels; ++c) {
        const double v = g.pixels[(static_cast<std::size_t>(y) * g.width + x) * g.channels + c];
        std::uint8_t& o = out.pixels[(static_cast<std::size_t>(y) * g.width + x) * g.channels + c];
        switch (kind) {
          case 0: o = clip(dark(rng)); break;
          case 1: o = clip(3 * v + 80); break;
          case 2: o = 128; break;
          case 3: o = g.pixels[(static_cast<std::size_t>(y) * g.width + (g.width - 1 - x)) * g.channels + c]; break;
          case 4: o = clip(255 - v); break;
          default: o = static_cast<std::uint8_t>(any(rng)); break;
        }
      }
  return out;
}

void score(const SkillModel& m, const Frame& f, Prediction& p, NoveltyClass& c) {
  m.predict(f, p);
  const auto& nv = m.novelty();
  const double rs = p.residual / nv.residual_threshold;
  const double ds = nv.distance_threshold > 0 ? p.distance / nv.distance_threshold : 0;
  c.score.push_back(p.status == PredictStatus::bad_input ? INFINITY : std::max(rs, ds));  // bad input: refused at any scale
  if (p.status == PredictStatus::unfamiliar_pattern) ++(p.refused_by == NoveltyTest::residual ? c.by_residual : c.by_distance);
}

Eigen::VectorXd random_pose(const Eigen::VectorXd& range, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd d(range.size());
  for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = range[i] * u(rng);
  return d;
}
}  // namespace

std::optional<OptionError> NoveltyOptions::check() const {
  if (genuine < 10 || genuine > 100000) return OptionError("NoveltyOptions.genuine", "must be in 10..100000");
  if (per_class < 1 || per_class > 100000) return OptionError("NoveltyOptions.per_class", "must be in 1..100000");
  if (servo_runs < 0 || servo_runs > 1000) return OptionError("NoveltyOptions.servo_runs", "must be in 0..1000");
  if (!(camera_noise >= 0 && camera_noise < 256)) return OptionError("NoveltyOptions.camera_noise", "must be in [0, 256)");
  if (!(light_jitter >= 0 && light_jitter <= 1)) return OptionError("NoveltyOptions.light_jitter", "must be in [0, 1]");
  return std::nullopt;
}

double NoveltyClass::refusal_rate(double scale) const {
  if (score.empty()) return 0;
  const auto n = std::count_if(score.begin(), score.end(), [&](double v) { return v > scale; });
  return static_cast<double>(n) / static_cast<double>(score.size());
}

NoveltySummary novelty(const NoveltyOptions& o, const ProgressFn& progress) {
  if (auto bad = o.check()) throw *bad;
  const detail::Workspace ws(o.out, "novelty");
  sim::CellOptions co;
  co.seed = o.seed;
  sim::ScenarioCell cell(o.scenario, co);
  const bool grasp = o.scenario == sim::Scenario::grasp;
  const std::vector<int> grid = !o.quick ? std::vector<int>{} : grasp ? std::vector<int>{5, 5, 5} : std::vector<int>{12, 12};
  NoveltySummary s;
  s.scenario = to_string(o.scenario);
  const Dataset data = Dataset::open(ws.collect(cell, grid, progress));
  s.training_images = static_cast<int>(data.size());
  SkillOptions so;
  so.eigenspace.components = 5;
  so.basis = {11, 7, 7, 5, 5};
  so.outputs = cell.spec().outputs;
  if (progress) progress({"novelty: train", 0, 1});
  const SkillModel m = SkillModel::fit(data, so);
  if (ws.kept()) m.save(s.model = ws.path("novelty_model.esk"));
  s.novelty = m.novelty();
  s.novelty.projections.resize(0, 0);
  s.novelty.held_out.resize(0, 0);

  // genuine frames: a cell of its own with camera noise and light jitter, random poses in range
  const int genuine = o.quick ? std::min(o.genuine, 40) : o.genuine;
  const int per_class = o.quick ? std::min(o.per_class, 20) : o.per_class;
  sim::CellOptions noisy = co;
  noisy.camera_noise = o.camera_noise, noisy.light_jitter = o.light_jitter, noisy.seed = o.seed + 1;
  sim::ScenarioCell gcell(o.scenario, noisy);
  std::mt19937_64 rng(o.seed + 101);
  Prediction p = m.make_prediction();
  NoveltyClass g{"genuine", "held-out frames at random poses within the range, camera noise and light jitter", true, {}, 0, 0};
  std::vector<Frame> kept;
  std::vector<Eigen::VectorXd> kept_poses;
  for (int i = 0; i < genuine; ++i) {
    const Eigen::VectorXd pose = random_pose(cell.spec().range, rng);
    gcell.set_displacement(pose);
    Frame f = gcell.sense();
    score(m, f, p, g);
    if (static_cast<int>(kept.size()) < per_class) kept.push_back(std::move(f)), kept_poses.push_back(pose);
    if (progress) progress({"novelty: genuine frames", static_cast<std::size_t>(i + 1), static_cast<std::size_t>(genuine)});
  }
  s.classes.push_back(std::move(g));

  // the scene changed
  TrialOptions to;
  to.servo.tolerance = cell.spec().tolerance;
  to.servo.max_steps = 20;
  const auto scenes = scene_classes(o.scenario);
  for (std::size_t ci = 0; ci < scenes.size(); ++ci) {
    const auto& sc = scenes[ci];
    sim::CellOptions vo = noisy;
    vo.scene = edited_scene(o.scenario, sc, ws.path(s.scenario + "_unfamiliar_" + std::to_string(ci) + ".xml"));
    sim::ScenarioCell vcell(o.scenario, vo);
    NoveltyClass c{sc.name, sc.description, false, {}, 0, 0};
    for (int i = 0; i < per_class; ++i) {
      vcell.set_displacement(random_pose(cell.spec().range, rng));
      score(m, vcell.sense(), p, c);
    }
    for (int r = 0; r < (o.quick ? std::min(o.servo_runs, 1) : o.servo_runs); ++r) {
      const TrialSummary t = run_trial(m, vcell, random_start(cell.spec().range, to.servo.tolerance, rng), to);
      ++s.servo_runs;
      s.servo_moved += t.servo.steps > 0;
      for (const auto& st : t.servo.trace) s.servo_moved_on_refused += st.moved && st.status == PredictStatus::unfamiliar_pattern;
    }
    if (progress) progress({"novelty: changed scenes", ci + 1, scenes.size()});
    s.classes.push_back(std::move(c));
  }
  // the camera's view spoilt
  Eigen::VectorXd mirror = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(cell.spec().outputs.size()));
  mirror[0] = -1;  // the image's x is the world's x: a mirrored view is the view from the mirrored pose,
  if (grasp) mirror[2] = -1;  // … turned the other way round the vertical
  for (int k = 0; k < static_cast<int>(std::size(kSpoils)); ++k) {
    NoveltyClass c{kSpoils[k].name, kSpoils[k].description, false, {}, 0, 0};
    double err = 0, err_mirrored = 0;
    int accepted = 0;
    for (std::size_t i = 0; i < kept.size(); ++i) {
      Frame sf = kept[i];
      sf.images[0] = spoil(kept[i].images[0], k, rng);
      score(m, sf, p, c);
      if (k == 3 && p.status != PredictStatus::unfamiliar_pattern && p.status != PredictStatus::bad_input) {
        const Eigen::VectorXd truth = -kept_poses[i];  // the correction back to the goal
        err += (p.action - truth).cwiseAbs().mean();
        err_mirrored += (p.action - mirror.cwiseProduct(truth)).cwiseAbs().mean();
        ++accepted;
      }
    }
    if (k == 3 && accepted) {
      s.flipped_accepted = accepted;
      s.flipped_error = err / accepted;
      s.flipped_mirrored_error = err_mirrored / accepted;
    }
    s.classes.push_back(std::move(c));
  }
  for (int i = 0; i <= 40; ++i) s.scales.push_back(std::pow(10.0, -0.6 + 1.2 * i / 40.0));  // 0.25 … 4
  if (ws.kept()) write(s, ws.path(""));
  return s;
}

std::string NoveltySummary::full_report() const {
  std::string r;
  char line[400];
  std::snprintf(line, sizeof line,
                "Novelty (%s, %d training images): refuse a frame farther than %.4g from the %d-eigenvector space or\n"
                "  %.4g from every training projection in it (thresholds from %d-fold held-out training frames; %.2f%% of\n"
                "  them refused — the stated false-refusal rate)\n",
                scenario.c_str(), training_images, novelty.residual_threshold, novelty.components,
                novelty.distance_threshold, novelty.folds, 100 * novelty.false_refusal);
  r += line;
  std::snprintf(line, sizeof line, "  %-14s %6s %9s %9s %9s   %s\n", "frames", "count", "refused", "residual", "distance",
                "what they show");
  r += line;
  for (const auto& c : classes) {
    std::snprintf(line, sizeof line, "  %-14s %6zu %8.1f%% %9d %9d   %s\n", c.name.c_str(), c.score.size(),
                  100 * c.refusal_rate(), c.by_residual, c.by_distance, c.description.c_str());
    r += line;
  }
  std::snprintf(line, sizeof line,
                "  closed loops in the changed scenes: %d runs, %d moved at all (their first frames accepted), %d moves on a "
                "refused frame\n",
                servo_runs, servo_moved, servo_moved_on_refused);
  r += line;
  if (flipped_accepted) {
    std::snprintf(line, sizeof line,
                  "  flipped frames accepted: %d — their corrections are those of the mirrored pose (mean error %.3g vs %.3g\n"
                  "  from the true pose): the scene is mirror-symmetric, so a mirrored view is a genuine view of another pose\n",
                  flipped_accepted, flipped_mirrored_error, flipped_error);
    r += line;
  }
  r += "  trade-off (both thresholds × s): refused genuine / worst-refused unfamiliar class\n   ";
  for (double sc : {0.5, 0.75, 1.0, 1.5, 2.0, 3.0}) {
    double worst = 1;
    for (const auto& c : classes)
      if (!c.genuine) worst = std::min(worst, c.refusal_rate(sc));
    std::snprintf(line, sizeof line, " s=%.2g: %.1f%%/%.1f%%", sc, 100 * classes.front().refusal_rate(sc), 100 * worst);
    r += line;
  }
  return r + "\n";
}

}  // namespace eigenskill::experiments
