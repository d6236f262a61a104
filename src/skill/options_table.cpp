// SkillOptions by name (skill.hpp): one table of names, kinds, help and accessors that the
// command line and the Python module are both generated from.
#include <cmath>
#include <functional>

#include "../util/text.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill {
namespace {
struct Entry {
  OptionInfo info;
  std::function<std::string(const SkillOptions&)> get;
  std::function<void(SkillOptions&, const std::string&)> set;
};

[[noreturn]] void bad(const std::string& name, const std::string& value, const std::string& want) {
  throw OptionError(name, "'" + value + "' is not " + want);
}
int to_int(const std::string& n, const std::string& v) {
  long long x = 0;
  if (!util::parse_int(v, x) || x < -2147483647LL || x > 2147483647LL) bad(n, v, "a whole number");
  return static_cast<int>(x);
}
double to_real(const std::string& n, const std::string& v) {
  double x = 0;
  if (!util::parse_double(v, x) || !std::isfinite(x)) bad(n, v, "a finite number");
  return x;
}
bool to_flag(const std::string& n, const std::string& v) {
  if (v == "true" || v == "1" || v == "True") return true;
  if (v == "false" || v == "0" || v == "False") return false;
  bad(n, v, "true or false");
}
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
std::vector<std::string> names(const std::string& v) {
  std::vector<std::string> out;
  for (auto& x : util::split(v))
    if (!x.empty()) out.push_back(x);
  return out;
}

const std::vector<Entry>& entries() {
  using O = SkillOptions;
  static const std::vector<Entry> e = {
      {{"components", "text", "",
        "eigenvectors n: auto (two more than the outputs, within 5..8: 5 for 3 axes, 8 for 6) or 1..8 (0: no PCA, "
        "the numeric inputs straight to the controller)"},
       [](const O& o) {
         return o.eigenspace.components == SkillOptions::kAutoComponents ? std::string("auto") : std::to_string(o.eigenspace.components);
       },
       [](O& o, const std::string& v) {
         o.eigenspace.components = v == "auto" ? SkillOptions::kAutoComponents : to_int("components", v);
       }},
      {{"controller", "text", "", "bspline (the paper's), knn (parametric eigenspace) or linear"},
       [](const O& o) { return to_string(o.controller); }, [](O& o, const std::string& v) { o.controller = controller_from_string(v); }},
      {{"projection", "text", "",
        "online projection: auto (fixed point where it agrees with float), float or fixed (integer sums over 8-bit frames)"},
       [](const O& o) { return to_string(o.projection); },
       [](O& o, const std::string& v) { o.projection = projection_from_string(v); }},
      {{"order", "int", "", "order of the B-spline basis functions (3 = quadratic, §4)"},
       [](const O& o) { return std::to_string(o.order); }, [](O& o, const std::string& v) { o.order = to_int("order", v); }},
      {{"basis", "ints", "", "basis functions per component, e.g. 11,7,7 (empty: 11,7,7,5,5,3,3,3)"},
       [](const O& o) {
         std::vector<std::string> s;
         for (int b : o.basis) s.push_back(std::to_string(b));
         return util::join(s);
       },
       [](O& o, const std::string& v) {
         o.basis.clear();
         for (const auto& x : names(v)) o.basis.push_back(to_int("basis", x));
       }},
      {{"solver", "text", "", "eigenspace solver: auto, exact, jacobi (the paper's), randomized, krylov (block Krylov; auto beyond 1,000 frames), gha (perceptron)"},
       [](const O& o) { return to_string(o.eigenspace.solver); },
       [](O& o, const std::string& v) { o.eigenspace.solver = solver_from_string(v); }},
      {{"streaming", "flag", "", "fit the eigenspace from disk batch by batch (data larger than memory)"},
       [](const O& o) { return o.streaming ? "true" : "false"; }, [](O& o, const std::string& v) { o.streaming = to_flag("streaming", v); }},
      {{"fit", "text", "", "control vertices by gd (gradient descent, §3.2) or lsq (least squares)"},
       [](const O& o) { return to_string(o.training.method); },
       [](O& o, const std::string& v) { o.training.method = fit_method_from_string(v); }},
      {{"adapt_knots", "flag", "", "move the interior knots to reduce the error (§3.2 step 7)"},
       [](const O& o) { return o.training.adapt_knots ? "true" : "false"; },
       [](O& o, const std::string& v) { o.training.adapt_knots = to_flag("adapt_knots", v); }},
      {{"knot_passes", "int", "", "passes of knot adaptation"}, [](const O& o) { return std::to_string(o.training.knot_passes); },
       [](O& o, const std::string& v) { o.training.knot_passes = to_int("knot_passes", v); }},
      {{"quantile_knots", "flag", "", "interior knots at the quantiles of the training projections"},
       [](const O& o) { return o.quantile_knots ? "true" : "false"; },
       [](O& o, const std::string& v) { o.quantile_knots = to_flag("quantile_knots", v); }},
      {{"max_flops", "float", "",
        "refuse a training estimated to cost more floating-point operations than this (2e12: a few minutes)"},
       [](const O& o) { return num(o.training.max_flops); },
       [](O& o, const std::string& v) { o.training.max_flops = to_real("max_flops", v); }},
      {{"epochs", "int", "", "gradient-descent epochs"}, [](const O& o) { return std::to_string(o.training.epochs); },
       [](O& o, const std::string& v) { o.training.epochs = to_int("epochs", v); }},
      {{"rate", "float", "", "gradient-descent step η in (0, 2)"}, [](const O& o) { return num(o.training.rate); },
       [](O& o, const std::string& v) { o.training.rate = to_real("rate", v); }},
      {{"rate_decay", "float", "", "η_e = η / (1 + decay·e)"}, [](const O& o) { return num(o.training.rate_decay); },
       [](O& o, const std::string& v) { o.training.rate_decay = to_real("rate_decay", v); }},
      {{"batch", "flag", "", "full-batch gradient descent instead of per-sample LMS"},
       [](const O& o) { return o.training.batch ? "true" : "false"; }, [](O& o, const std::string& v) { o.training.batch = to_flag("batch", v); }},
      {{"smoothness", "float-or-auto", "",
        "least-squares penalty on neighbouring control-vertex differences: auto (chosen per output by generalised "
        "cross-validation; 1e-2 for frames of fewer than 10 distinct patterns) or a value (scale-free: relative "
        "to the data's weight)"},
       [](const O& o) { return o.training.choose_smoothness ? std::string("auto") : num(o.training.smoothness); },
       [](O& o, const std::string& v) {
         o.training.choose_smoothness = v == "auto";
         if (!o.training.choose_smoothness) o.training.smoothness = to_real("smoothness", v);
       }},
      {{"scenarios", "floats", "",
        "local scenarios (§6): for each fraction, a finer model on the frames within it of the labels' extent, "
        "used near the goal, e.g. 0.25 (record dense data there: sim collect --grid 7,7,7 --grid 6,6,6@0.25)"},
       [](const O& o) {
         std::vector<std::string> v;
         for (double f : o.scenarios) v.push_back(num(f));
         return util::join(v);
       },
       [](O& o, const std::string& v) {
         o.scenarios.clear();
         for (const auto& x : names(v)) o.scenarios.push_back(to_real("scenarios", x));
       }},
      {{"scenario_outputs", "names", "",
        "the outputs the local scenarios narrow (default: all); the others keep their whole range in each, e.g. "
        "dx,dy,dth for a hand camera's depth (record: --grid 7,7,5,7 --grid 5,5,5,5@0.15,0.15,1,0.15)"},
       [](const O& o) { return util::join(o.scenario_outputs); },
       [](O& o, const std::string& v) { o.scenario_outputs = names(v); }},
      {{"folds", "int", "", "k-fold cross-validation of the controller (0: none)"},
       [](const O& o) { return std::to_string(o.validation_folds); },
       [](O& o, const std::string& v) { o.validation_folds = to_int("folds", v); }},
      {{"inputs", "names", "", "numeric sensor columns fed in beside the images, e.g. fx,fy,fz,tx,ty,tz"},
       [](const O& o) { return util::join(o.inputs); }, [](O& o, const std::string& v) { o.inputs = names(v); }},
      {{"outputs", "names", "", "motion columns to learn (default: the dataset's '# outputs:' line)"},
       [](const O& o) { return util::join(o.outputs); }, [](O& o, const std::string& v) { o.outputs = names(v); }},
      {{"input_weight", "float", "", "weight of the numeric inputs against the image (§6 fusion)"},
       [](const O& o) { return num(o.preprocess.numeric.weight); },
       [](O& o, const std::string& v) { o.preprocess.numeric.weight = static_cast<float>(to_real("input_weight", v)); }},
      {{"roi", "roi", "", "region of interest X,Y,W,H cropped from the image (§5.1)"},
       [](const O& o) { return o.preprocess.images.empty() || !o.preprocess.images[0].roi ? "" : o.preprocess.images[0].roi->str(); },
       [](O& o, const std::string& v) {
         if (o.preprocess.images.empty()) o.preprocess.images.emplace_back();
         if (v.empty())
           o.preprocess.images[0].roi.reset();
         else
           o.preprocess.images[0].roi = Roi::parse(v);
       }},
      {{"resize", "text", "",
        "shrink each (cropped) frame to WxH by area averaging, e.g. 192x144: the model keeps the step, so an adapter "
        "sends the camera's frame as it comes"},
       [](const O& o) {
         if (o.preprocess.images.empty() || !o.preprocess.images[0].resize_width) return std::string();
         return std::to_string(o.preprocess.images[0].resize_width) + "x" + std::to_string(o.preprocess.images[0].resize_height);
       },
       [](O& o, const std::string& v) {
         if (o.preprocess.images.empty()) o.preprocess.images.emplace_back();
         auto& im = o.preprocess.images[0];
         im.resize_width = im.resize_height = 0;
         if (v.empty() || v == "none") return;
         const auto x = v.find('x');
         if (x == std::string::npos) bad("resize", v, "a size WxH, e.g. 192x144");
         im.resize_width = to_int("resize", v.substr(0, x));
         im.resize_height = to_int("resize", v.substr(x + 1));
         if (im.resize_width < 1 || im.resize_height < 1 || im.resize_width > 4096 || im.resize_height > 4096)
           bad("resize", v, "a size WxH with W, H in 1..4096");
       }},
      {{"filter", "text", "", "image representation: none (brightness) or gradient (Sobel)"},
       [](const O& o) { return o.preprocess.images.empty() ? "none" : to_string(o.preprocess.images[0].filter); },
       [](O& o, const std::string& v) {
         if (o.preprocess.images.empty()) o.preprocess.images.emplace_back();
         o.preprocess.images[0].filter = image_filter_from_string(v);
       }},
      {{"colour", "flag", "", "keep R, G, B as separate inputs (Fig. 13)"},
       [](const O& o) { return !o.preprocess.images.empty() && o.preprocess.images[0].colour ? "true" : "false"; },
       [](O& o, const std::string& v) {
         if (o.preprocess.images.empty()) o.preprocess.images.emplace_back();
         o.preprocess.images[0].colour = to_flag("colour", v);
       }},
      {{"balance", "flag", "", "give each modality the same total energy"},
       [](const O& o) { return o.preprocess.balance ? "true" : "false"; },
       [](O& o, const std::string& v) { o.preprocess.balance = to_flag("balance", v); }},
      {{"c", "float", "", "energy normalisation constant c (§3.1)"}, [](const O& o) { return num(o.preprocess.c); },
       [](O& o, const std::string& v) { o.preprocess.c = static_cast<float>(to_real("c", v)); }},
      {{"knot_margin", "float", "", "knot range = training range widened by this fraction each side"},
       [](const O& o) { return num(o.knot_margin); }, [](O& o, const std::string& v) { o.knot_margin = to_real("knot_margin", v); }},
      {{"domain", "text", "",
        "known domain of controller inputs as their knot range, e.g. x1=0:1,x2=-1:1 (inputs: the numeric columns, or p1..pn "
        "with PCA); others: the training range widened by knot_margin"},
       [](const O& o) {
         std::vector<std::string> items;
         for (const auto& d : o.domain) items.push_back(d.input + "=" + num(d.lo) + ":" + num(d.hi));
         return util::join(items);
       },
       [](O& o, const std::string& v) {
         o.domain.clear();
         for (const auto& item : names(v)) {
           const auto eq = item.find('='), colon = item.find(':', eq == std::string::npos ? 0 : eq);
           SkillOptions::InputDomain d;
           if (eq == std::string::npos || eq == 0 || colon == std::string::npos) bad("domain", item, "NAME=LO:HI");
           d.input = item.substr(0, eq);
           d.lo = to_real("domain", item.substr(eq + 1, colon - eq - 1));
           d.hi = to_real("domain", item.substr(colon + 1));
           o.domain.push_back(d);
         }
       }},
      {{"auto", "flag", "",
        "choose the eigenvectors (3, 5, 7) and the basis counts (the default grid or one 2/3 as fine) by validation error"},
       [](const O& o) { return o.auto_select ? "true" : "false"; },
       [](O& o, const std::string& v) { o.auto_select = to_flag("auto", v); }},
      {{"neighbours", "int", "", "knn: neighbours"}, [](const O& o) { return std::to_string(o.knn_neighbours); },
       [](O& o, const std::string& v) { o.knn_neighbours = to_int("neighbours", v); }},
      {{"unfamiliar_factor", "float", "",
        "refuse a frame when a novelty distance exceeds this × the 99th percentile of held-out training frames'"},
       [](const O& o) { return num(o.unfamiliar_factor); },
       [](O& o, const std::string& v) { o.unfamiliar_factor = to_real("unfamiliar_factor", v); }},
      {{"novelty_components", "int", "", "eigenvectors the novelty tests look in (>= components; the first n feed the controller)"},
       [](const O& o) { return std::to_string(o.novelty_components); },
       [](O& o, const std::string& v) { o.novelty_components = to_int("novelty_components", v); }},
      {{"novelty_folds", "int", "", "cross-validation folds that calibrate the novelty thresholds (0: on the training frames)"},
       [](const O& o) { return std::to_string(o.novelty_folds); },
       [](O& o, const std::string& v) { o.novelty_folds = to_int("novelty_folds", v); }},
      {{"power_iterations", "int", "", "randomized/streaming solver: power iterations"},
       [](const O& o) { return std::to_string(o.eigenspace.power_iterations); },
       [](O& o, const std::string& v) { o.eigenspace.power_iterations = to_int("power_iterations", v); }},
      {{"gha_epochs", "int", "", "gha solver: epochs"}, [](const O& o) { return std::to_string(o.eigenspace.gha_epochs); },
       [](O& o, const std::string& v) { o.eigenspace.gha_epochs = to_int("gha_epochs", v); }},
      {{"seed", "int", "", "seed of the randomized solvers and of gradient descent"},
       [](const O& o) { return std::to_string(o.eigenspace.seed); },
       [](O& o, const std::string& v) {
         long long x = 0;
         if (!util::parse_int(v, x) || x < 0) bad("seed", v, "a whole number >= 0");
         o.eigenspace.seed = o.training.seed = static_cast<std::uint64_t>(x);
       }},
  };
  return e;
}
}  // namespace

const std::vector<OptionInfo>& skill_option_table() {
  static const std::vector<OptionInfo> table = [] {
    std::vector<OptionInfo> t;
    const SkillOptions defaults;
    for (const auto& e : entries()) {
      t.push_back(e.info);
      t.back().default_value = e.get(defaults);
    }
    return t;
  }();
  return table;
}

void set_skill_option(SkillOptions& o, const std::string& name, const std::string& value) {
  for (const auto& e : entries())
    if (e.info.name == name) return e.set(o, value);
  throw OptionError(name, "no such option");
}

std::string get_skill_option(const SkillOptions& o, const std::string& name) {
  for (const auto& e : entries())
    if (e.info.name == name) return e.get(o);
  throw OptionError(name, "no such option");
}

}  // namespace eigenskill
