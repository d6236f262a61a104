// eigenskill train: fit the cascade preprocess → eigenspace → controller on a dataset.
#include "../util/files.hpp"
#include "common.hpp"

namespace eigenskill::cli {
namespace {
struct TrainArgs {
  std::string data, out, controller = "bspline", solver = "auto", fit = "lsq", basis, inputs, outputs, roi,
                         filter = "none", smoothness = "auto";
  int components = 5, order = 3, epochs = 2000, knot_passes = 3, neighbours = 4, power_iterations = 7, gha_epochs = 150,
      folds = 5;
  double rate = 0.5, rate_decay = 0.01, c = 1.0, input_weight = 1.0, margin = 0.05, unfamiliar = 2.0;
  bool adapt_knots = false, quantile_knots = false, colour = false, balance = false, streaming = false, batch = false,
       json_out = false;
  std::uint64_t seed = 1;
};

SkillOptions skill_options(const TrainArgs& a) {
  SkillOptions o;
  o.eigenspace.components = a.components;
  o.eigenspace.solver = solver_from_string(a.solver);
  o.eigenspace.seed = a.seed;
  o.eigenspace.power_iterations = a.power_iterations;
  o.eigenspace.gha_epochs = a.gha_epochs;
  o.streaming = a.streaming;
  o.controller = controller_from_string(a.controller);
  o.order = a.order;
  if (!a.basis.empty()) o.basis = split_ints(a.basis, "--basis");
  o.quantile_knots = a.quantile_knots;
  o.knot_margin = a.margin;
  o.knn_neighbours = a.neighbours;
  o.unfamiliar_factor = a.unfamiliar;
  o.validation_folds = a.folds;
  o.inputs = split_names(a.inputs);
  o.outputs = split_names(a.outputs);
  o.training.method = fit_method_from_string(a.fit);
  o.training.epochs = a.epochs;
  o.training.rate = a.rate;
  o.training.rate_decay = a.rate_decay;
  o.training.batch = a.batch;
  o.training.choose_smoothness = a.smoothness == "auto";
  if (!o.training.choose_smoothness) {
    const auto v = split_numbers(a.smoothness, "--smoothness");
    if (v.size() != 1) throw UsageError("--smoothness: give auto or one number, e.g. 1e-3");
    o.training.smoothness = v[0];
  }
  o.training.adapt_knots = a.adapt_knots;
  o.training.knot_passes = a.knot_passes;
  o.training.seed = a.seed;
  o.preprocess.c = static_cast<float>(a.c);
  o.preprocess.balance = a.balance;
  o.preprocess.images[0].colour = a.colour;
  o.preprocess.images[0].filter = image_filter_from_string(a.filter);
  if (!a.roi.empty()) o.preprocess.images[0].roi = Roi::parse(a.roi);
  o.preprocess.numeric.weight = static_cast<float>(a.input_weight);
  return o;
}

void add_options(CLI::App* s, TrainArgs& a) {
  s->add_option("--data", a.data, "dataset folder (labels.csv + images) or a numeric CSV file")->required();
  s->add_option("--out", a.out, "model file to write")->required();
  s->add_option("--components,-n", a.components, "eigenvectors n (0: no PCA, numeric inputs straight to the controller)")
      ->capture_default_str();
  s->add_option("--controller", a.controller, "bspline (the paper's), knn (parametric eigenspace) or linear")
      ->capture_default_str();
  s->add_option("--order", a.order, "order of the B-spline basis functions (3 = quadratic, §4)")->capture_default_str();
  s->add_option("--basis", a.basis, "basis functions per component, e.g. 11,7,7 (default 11,7,7,5,5,3,3,3)");
  s->add_option("--solver", a.solver,
                "eigenspace solver: auto, exact (covariance/Gram eigendecomposition), jacobi (the paper's), randomized, "
                "gha (perceptron)")
      ->capture_default_str();
  s->add_flag("--streaming", a.streaming, "fit the eigenspace from disk batch by batch (data larger than memory)");
  s->add_option("--fit", a.fit, "control vertices by gd (gradient descent, §3.2) or lsq (least squares)")->capture_default_str();
  s->add_flag("--adapt-knots", a.adapt_knots, "move the interior knots to reduce the error (§3.2 step 7)");
  s->add_option("--knot-passes", a.knot_passes, "passes of knot adaptation")->capture_default_str();
  s->add_flag("--quantile-knots", a.quantile_knots, "interior knots at the quantiles of the training projections");
  s->add_option("--epochs", a.epochs, "gradient-descent epochs")->capture_default_str();
  s->add_option("--rate", a.rate, "gradient-descent step η in (0, 2)")->capture_default_str();
  s->add_option("--rate-decay", a.rate_decay, "η_e = η / (1 + decay·e)")->capture_default_str();
  s->add_flag("--batch", a.batch, "full-batch gradient descent instead of per-sample LMS");
  s->add_option("--smoothness", a.smoothness,
                "least-squares penalty on neighbouring control-vertex differences: auto (chosen per output by "
                "generalised cross-validation) or a value (scale-free: relative to the data's weight)")
      ->capture_default_str();
  s->add_option("--folds", a.folds, "k-fold cross-validation of the controller (0: none)")->capture_default_str();
  s->add_option("--inputs", a.inputs, "numeric sensor columns fed in beside the images, e.g. fx,fy,fz,tx,ty,tz");
  s->add_option("--outputs", a.outputs, "motion columns to learn (default: the dataset's '# outputs:' line)");
  s->add_option("--input-weight", a.input_weight, "weight of the numeric inputs against the image (§6 fusion)")
      ->capture_default_str();
  s->add_option("--roi", a.roi, "region of interest X,Y,W,H cropped from the image (§5.1)");
  s->add_option("--filter", a.filter, "image representation: none (brightness) or gradient (Sobel)")->capture_default_str();
  s->add_flag("--colour", a.colour, "keep R, G, B as separate inputs (Fig. 13)");
  s->add_flag("--balance", a.balance, "give each modality the same total energy");
  s->add_option("--c", a.c, "energy normalisation constant c (§3.1)")->capture_default_str();
  s->add_option("--knot-margin", a.margin, "knot range = training range widened by this fraction")->capture_default_str();
  s->add_option("--neighbours", a.neighbours, "knn: neighbours")->capture_default_str();
  s->add_option("--unfamiliar-factor", a.unfamiliar, "unfamiliar when the residual exceeds this × the 99th percentile of training")
      ->capture_default_str();
  s->add_option("--power-iterations", a.power_iterations, "randomized/streaming solver: power iterations")->capture_default_str();
  s->add_option("--gha-epochs", a.gha_epochs, "gha solver: epochs")->capture_default_str();
  s->add_option("--seed", a.seed, "seed of the randomized solvers and of gradient descent")->capture_default_str();
  s->add_flag("--json", a.json_out, "print the summary as JSON");
}

void run(const TrainArgs& a) {
  const Dataset data = Dataset::open(a.data);
  // Never write the model over the data it is trained on.
  bool is_data = util::same_file(a.out, data.csv()) || util::same_file(a.out, a.data);
  if (std::FILE* f = std::fopen(a.out.c_str(), "rb")) {  // an existing target: is it one of the images?
    std::fclose(f);
    for (std::size_t r = 0; r < data.size() && !is_data; ++r)
      for (std::size_t c = 0; c < data.image_columns().size() && !is_data; ++c) is_data = util::same_file(a.out, data.image_path(r, c));
  }
  if (is_data) throw UsageError("--out '" + a.out + "' is part of the training data; give another file name");
  util::check_writable_target<Error>(a.out, "--out");
  Progress bar("train");
  const SkillModel m = SkillModel::fit(data, skill_options(a), bar.fn());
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
    j["components"] = m.eigenspace().components();
    j["explained_variance"] = to_json(m.eigenspace().explained_variance_ratio());
    j["pattern_size"] = m.eigenspace().dim();
    j["eigenspace_termination"] = to_string(s.eigenspace.termination);
  }
  j["termination"] = to_string(s.controller.termination);
  j["termination_message"] = s.controller.message;
  j["training_rms"] = to_json(s.training_rms);
  if (s.validation_rms.size()) {
    j["validation_rms"] = to_json(s.validation_rms);
    j["validation_folds"] = s.validation_folds;
  }
  if (a.json_out) {
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("trained {} on {} frames → {}\n", to_string(m.controller().kind()), data.size(), a.out);
  if (m.has_eigenspace())
    fmt::print("  eigenspace: {} of {} values, {}; explained variance {:.1f}%\n", m.eigenspace().components(),
               m.eigenspace().dim(), s.eigenspace.brief(), 100 * m.eigenspace().explained_variance_ratio().sum());
  fmt::print("  controller: {} — {}\n", to_string(s.controller.termination), s.controller.message);
  for (std::size_t i = 0; i < m.output_columns().size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const std::string unit = m.output_units()[i].empty() ? "" : " " + m.output_units()[i];
    fmt::print("  {:<6} training RMS {:.4g}{}", m.output_columns()[i], s.training_rms[k], unit);
    if (s.validation_rms.size()) fmt::print(", {}-fold validation RMS {:.4g}{} (expected on new frames)", s.validation_folds, s.validation_rms[k], unit);
    fmt::print("\n");
  }
}
}  // namespace

void register_train(CLI::App* s) {
  auto a = std::make_shared<TrainArgs>();
    add_options(s, *a);
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
