// eigenskill predict: the motion correction for each frame, with diagnostics.
#include "common.hpp"

namespace eigenskill::cli {
namespace {
struct PredictArgs {
  std::string model, values;
  std::vector<std::string> images;
  bool json = false;
};

void run(const PredictArgs& a) {
  const SkillModel m = SkillModel::load(a.model);
  Prediction p = m.make_prediction();
  const auto nimg = m.image_columns().size();
  if (nimg == 0 && !a.images.empty()) throw UsageError("predict: the model takes no images; give --values");
  if (nimg == 0 && a.values.empty()) throw UsageError("predict: give --values for a numeric model");
  if (nimg > 0 && (a.images.empty() || a.images.size() % nimg))
    throw UsageError("predict: the model takes " + std::to_string(nimg) + " image(s) per frame; got " +
                     std::to_string(a.images.size()));
  const std::vector<double> vals = split_numbers(a.values, "--values");
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  const std::size_t frames = nimg ? a.images.size() / nimg : 1;
  bool any_refused = false;
  for (std::size_t f = 0; f < frames; ++f) {
    nlohmann::ordered_json j;
    if (nimg) j["image"] = a.images[f * nimg];
    Frame frame;
    std::string mismatch;
    try {
      mismatch = read_frame_images(m, {a.images.begin() + static_cast<std::ptrdiff_t>(f * nimg),
                                       a.images.begin() + static_cast<std::ptrdiff_t>((f + 1) * nimg)}, frame);
    } catch (const ImageError& e) {  // one unreadable frame does not stop the batch
      j["status"] = "error";
      j["reason"] = e.what();
      out.push_back(j);
      any_refused = true;
      continue;
    }
    frame.values = vals;
    m.predict(frame, p);
    const nlohmann::ordered_json answer = mismatch.empty() ? prediction_json(m, p) : refusal_json(m, frame.status, mismatch);
    for (const auto& [k, v] : answer.items()) j[k] = v;
    any_refused |= refused(p.status);
    out.push_back(j);
  }
  if (a.json) {
    fmt::print("{}\n", util::json_text(out, 2));
  } else {
    for (const auto& j : out) {
      fmt::print("{}:", j.contains("image") ? j["image"].get<std::string>() : "values");
      if (j["status"] != "bad_input" && j["status"] != "error")
        for (auto& [k, v] : j["action"].items()) fmt::print(" {}={:.4g}", k, v.get<double>());
      fmt::print("  [{}", j["status"].get<std::string>());
      if (j.contains("reason")) fmt::print(": {}", j["reason"].get<std::string>());
      if (j.contains("residual") && j["status"] != "error" && j["status"] != "bad_input")
        fmt::print(", residual {:.3g} of {:.3g}, distance {:.3g} of {:.3g}", j["residual"].get<double>(),
                   j["residual_threshold"].get<double>(), j["distance"].get<double>(),
                   j["distance_threshold"].get<double>());
      if (j.contains("refused_by")) fmt::print("; refused by the {} test", j["refused_by"].get<std::string>());
      fmt::print("]\n");
    }
  }
  if (any_refused) exit_code() = kExitRefused;
}
}  // namespace

void register_predict(CLI::App* s) {
  auto a = std::make_shared<PredictArgs>();
  s->add_option("--model", a->model, "model file")->required();
  s->add_option("images", a->images, "image files (one frame each; several per frame for multi-image models)");
  s->add_option("--values", a->values, "numeric inputs of the frame (numeric models, or sensor inputs)");
  s->add_flag("--json", a->json, "JSON output");
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
