// eigenskill inspect: eigenvalues, explained variance, grid, knots, fuzzy rules, how it was fitted.
#include "common.hpp"

namespace eigenskill::cli {
namespace {
struct InspectArgs {
  std::string model;
  bool rules = false, json = false;
  long max_rules = 50;
};

void run(const InspectArgs& a) {
  const SkillModel m = SkillModel::load(a.model);
  const auto& s = m.fit_summary();
  nlohmann::json j;
  j["controller"] = to_string(m.controller().kind());
  j["outputs"] = m.output_columns();
  j["units"] = m.output_units();
  j["inputs"] = m.input_columns();
  j["images"] = m.image_columns();
  // what each image column takes from the camera and what the model makes of it (the steps it applies itself)
  j["image_inputs"] = nlohmann::json::array();
  const auto& pre = m.preprocessor();
  for (std::size_t i = 0; i < pre.input_shapes().size(); ++i) {
    const auto& sh = pre.input_shapes()[i];
    j["image_inputs"].push_back({{"column", i < m.image_columns().size() ? m.image_columns()[i] : ""},
                                 {"width", sh[0]}, {"height", sh[1]}, {"channels", sh[2]}});
  }
  j["image_modalities"] = nlohmann::json::array();
  for (std::size_t k = 0; k < pre.options().images.size() && k < pre.blocks().size(); ++k) {
    const auto& im = pre.options().images[k];
    const auto& b = pre.blocks()[k];
    j["image_modalities"].push_back(
        {{"source", im.source}, {"roi", im.roi ? im.roi->str() : ""},
         {"resize", im.resize_width ? fmt::format("{}x{}", im.resize_width, im.resize_height) : ""},
         {"colour", im.colour}, {"filter", to_string(im.filter)}, {"pattern_width", b.width}, {"pattern_height", b.height},
         {"pattern_channels", b.channels}, {"pattern_size", b.size}});
  }
  j["fingerprint"] = fmt::format("{:016x}", m.data_fingerprint());
  j["fit"] = nlohmann::json::parse(to_json(s));
  if (m.has_eigenspace()) {
    const auto& e = m.eigenspace();
    j["components"] = m.components();  // n, the controller's inputs, as in train --json (docs/glossary.md)
    j["eigenspace"] = {{"components", e.components()},  // N: the eigenvectors it holds (the novelty tests use all)
                       {"dim", e.dim()},
                       {"samples", e.samples()},
                       {"solver", e.solver()},
                       {"termination", to_string(e.summary().termination)},
                       {"eigenvalues", to_json(e.eigenvalues().cast<double>())},
                       {"spectrum", to_json(e.spectrum())},
                       {"explained_variance_ratio", to_json(e.explained_variance_ratio())}};
    const auto& nv = m.novelty();
    j["novelty"] = nlohmann::json::parse(to_json(nv));
    j["novelty"]["unfamiliar_factor"] = m.options().unfamiliar_factor;  // the option that scales both thresholds
    j["projection"] = {{"path", to_string(m.projection())},
                       {"deviation_of_range", s.projection_deviation},
                       {"deviation_of_validation_rms", s.projection_of_error},
                       {"novelty_shift_of_threshold", s.projection_novelty_shift}};
  }
  std::vector<std::string> in_names;
  for (int i = 0; i < m.controller().inputs(); ++i)
    in_names.push_back(m.has_eigenspace() ? "p" + std::to_string(i + 1) : m.input_columns()[static_cast<std::size_t>(i)]);
  const BsplineController* b = m.bspline();
  if (b) {
    nlohmann::json knots = nlohmann::json::array();
    for (const auto& k : b->knots()) knots.push_back({{"order", k.order()}, {"knots", k.knots()}});
    j["grid"] = grid_text(b->knots());
    j["rules"] = b->rules();
    j["knots"] = knots;
    if (a.rules) j["rule_text"] = b->rules_text(in_names, m.output_columns(), a.max_rules);
  }
  j["scenarios"] = nlohmann::json::array();
  for (const auto& sc : m.scenarios()) {
    const auto& ss = sc.model->fit_summary();
    j["scenarios"].push_back({{"fraction", sc.fraction},
                              {"half_width", to_json(sc.half_width)},
                              {"frames", ss.frames},
                              {"explained_variance", sc.model->explained_variance()},
                              {"training_rms", to_json(ss.training_rms)},
                              {"validation_rms", to_json(ss.validation_rms)}});
  }
  if (a.json) {
    fmt::print("{}\n", util::json_text(j, 2));
    return;
  }
  fmt::print("model {}: {} controller, outputs {}\n", a.model, j["controller"].get<std::string>(),
             fmt::join(m.output_columns(), ","));
  for (const auto& in : j["image_inputs"])
    fmt::print("input: column '{}' takes {}x{} {} frames as the camera gives them\n", in["column"].get<std::string>(),
               in["width"].get<int>(), in["height"].get<int>(), in["channels"].get<int>() == 3 ? "colour" : "gray");
  for (const auto& md : j["image_modalities"])
    fmt::print("  image {}: {}{}{}{} → a {}x{}{} pattern of {} values\n", md["source"].get<int>(),
               md["roi"].get<std::string>().empty() ? "" : "crop " + md["roi"].get<std::string>() + ", ",
               md["resize"].get<std::string>().empty() ? "" : "area-average to " + md["resize"].get<std::string>() + ", ",
               md["colour"].get<bool>() ? "colour" : "gray",
               md["filter"].get<std::string>() == "none" ? "" : ", " + md["filter"].get<std::string>() + " filter",
               md["pattern_width"].get<int>(), md["pattern_height"].get<int>(),
               md["pattern_channels"].get<int>() == 3 ? "x3" : "", md["pattern_size"].get<long>());
  if (m.has_eigenspace()) {
    const auto& e = m.eigenspace();
    fmt::print("eigenspace: {} eigenvectors of {} values from {} patterns ({}); the controller uses the first {}\n",
               e.components(), e.dim(), e.samples(), e.summary().brief(), m.components());
    const Eigen::VectorXd cum = e.cumulative_explained_variance();
    const Eigen::Index show = std::min<Eigen::Index>(e.spectrum().size(), e.components() + 3);
    for (Eigen::Index i = 0; i < show; ++i)
      fmt::print("  {}{:<2} eigenvalue {:>11.5g}  explained {:>5.1f}%  cumulative {:>5.1f}%\n",
                 i < m.components() ? "a" : i < e.components() ? "·" : " ",
                 i + 1, e.spectrum()[i], 100 * e.spectrum()[i] / std::max(e.total_variance(), 1e-300), 100 * cum[i]);
    if (show < e.spectrum().size()) fmt::print("  … {} more eigenvalues\n", e.spectrum().size() - show);
    const auto& nv = m.novelty();
    fmt::print("novelty: refuse a frame farther than {:.4g} from the {}-eigenvector space or {:.4g} from every training "
               "projection in it\n",
               nv.residual_threshold, nv.components, nv.distance_threshold);
    if (nv.check_frames)
      fmt::print("  calibrated on {} check frames off the training design ({} × their 99th percentile): {:.2f}% of them "
                 "refused — the false-refusal rate to expect on genuine frames\n",
                 nv.check_frames, m.options().unfamiliar_factor, 100 * nv.false_refusal);
    else if (nv.folds)
      fmt::print("  calibrated on training frames held out by {}-fold cross-validation ({} × their 99th percentile): "
                 "{:.2f}% of them refused — the false-refusal rate to expect on genuine frames\n",
                 nv.folds, m.options().unfamiliar_factor, 100 * nv.false_refusal);
    else
      fmt::print("  calibrated on the training frames themselves (optimistic: retrain with --novelty-folds 5)\n");
    if (m.projection() == Projection::fixed)
      fmt::print("projection: fixed point (integer sums over the frame's bytes); on the training frames it moves actions by "
                 "at most {:.3g}% of the output range ({:.3g}% of the validation RMS)\n",
                 100 * s.projection_deviation, 100 * s.projection_of_error);
    else
      fmt::print("projection: float{}\n", s.projection_deviation >= 0
                                               ? fmt::format(" (fixed point would move actions by {:.3g}% of the range, "
                                                             "{:.3g}% of the validation RMS, novelty distances by {:.3g}% of "
                                                             "the threshold: over the 1%/5%/10% limits)",
                                                             100 * s.projection_deviation, 100 * s.projection_of_error,
                                                             100 * s.projection_novelty_shift)
                                               : std::string());
  }
  if (b) {
    fmt::print("B-spline grid {} = {} rules\n", j["grid"].get<std::string>(), b->rules());
    for (std::size_t i = 0; i < b->knots().size(); ++i) {
      const auto& k = b->knots()[i];
      fmt::print("  {} order {} knots [{:.4g}]\n", in_names[i], k.order(), fmt::join(k.knots(), ", "));
    }
    if (a.rules) fmt::print("{}", b->rules_text(in_names, m.output_columns(), a.max_rules));
  }
  for (std::size_t i = 0; i < m.scenarios().size(); ++i) {
    const auto& sc = m.scenarios()[i];
    const auto& ss = sc.model->fit_summary();
    fmt::print("local scenario {} (§6): frames within {:.3g} of the range, ±[{:.3g}] {}: {} frames, validation RMS [{:.3g}]\n",
               i + 1, sc.fraction, fmt::join(sc.half_width.data(), sc.half_width.data() + sc.half_width.size(), ", "),
               fmt::join(m.output_units(), "/"), ss.frames,
               fmt::join(ss.validation_rms.data(), ss.validation_rms.data() + ss.validation_rms.size(), ", "));
  }
  fmt::print("{}", m.training_report());
}
}  // namespace

void register_inspect(CLI::App* s) {
  auto a = std::make_shared<InspectArgs>();
  s->add_option("--model", a->model, "model file")->required();
  s->add_flag("--rules", a->rules, "print the fuzzy rules (IF p1 IS X1_i AND … THEN …)");
  s->add_option("--max-rules", a->max_rules, "at most this many rules (-1: all)")->capture_default_str();
  s->add_flag("--json", a->json, "JSON output");
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
