// eigenskill report: figures like the paper's and an index.html.
#include "common.hpp"
#include "eigenskill/report.hpp"

namespace eigenskill::cli {

void register_report(CLI::App* s) {
  auto a = std::make_shared<report::ReportOptions>();
  s->add_option("--out", a->out, "report folder")->required();
  s->add_option("--model", a->models, "model file(s): summary, spectrum, eigenimages, manifolds, control surfaces");
  s->add_option("--experiments", a->experiments, "folder(s) written by 'experiment … --out' or 'servo --trace'");
  s->add_option("--holdout", a->holdout, "a held-out dataset: each model's RMS and unfamiliar fraction on it");
  s->callback([a] { fmt::print("report: {}\n", report::write_report(*a)); });
}

}  // namespace eigenskill::cli
