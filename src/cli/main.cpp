// The eigenskill command: parses, calls the library, prints. One registration function per
// subcommand (train.cpp, predict.cpp, …); library errors naming an option field are reported
// with the flag that sets it.
#include <iostream>

#include "common.hpp"

namespace cli = eigenskill::cli;

int main(int argc, char** argv) {
  CLI::App app{"eigenskill — learn a sensor-based manipulation skill without hand-eye calibration:\n"
               "PCA of raw sensor patterns + an adaptive B-spline fuzzy controller."};
  app.set_version_flag("--version", std::string("eigenskill ") + EIGENSKILL_VERSION);
  app.add_flag("--quiet,-q", cli::quiet(), "no progress bars or informational lines");
  app.require_subcommand(1);
  app.fallthrough();  // --quiet also after the subcommand
  struct Subcommand {
    const char* name;
    const char* description;
    void (*add)(CLI::App*);
  };
  const Subcommand subcommands[] = {
#if EIGENSKILL_WITH_SIM
      {"sim", "the simulated robot cell (MuJoCo, offscreen): collect a dataset, view a frame", cli::register_sim},
#endif
      {"collect", "record a training dataset on your robot through the adapter protocol (§4.2, §7); resumable",
       cli::register_collect},
      {"train", "fit the cascade preprocess → eigenspace → controller on a dataset", cli::register_train},
      {"predict", "motion correction for each frame, with diagnostics; exit 3 when a frame is refused", cli::register_predict},
      {"serve", "keep a model loaded: one request per line (stdin or a local socket), one JSON line per answer",
       cli::register_serve},
      {"evaluate", "held-out RMS and max error per output", cli::register_evaluate},
      {"inspect", "eigenvalues, explained variance, grid, knots, fuzzy rules and how the model was fitted",
       cli::register_inspect},
      {"servo", "closed loop in the simulated cell or around your robot (--robot): sense → predict → move until the "
                "predicted correction is inside the tolerance",
       cli::register_servo},
#if EIGENSKILL_WITH_SIM
      {"experiment", "the paper's experiments end to end: fig3, table1, grasp; and dof, novelty", cli::register_experiment},
#endif
      {"report", "figures like the paper's and an index.html", cli::register_report},
  };
  // The subcommand being run: the first argument that is not a flag of the command itself.
  std::string wanted;
  for (int i = 1; i < argc && wanted.empty(); ++i)
    if (argv[i][0] != '-') wanted = argv[i];
#if !EIGENSKILL_WITH_SIM
  if (wanted == "sim" || wanted == "experiment") {
    std::cerr << "eigenskill: '" << wanted << "' needs the simulated cell, and this eigenskill was built without it "
              << "(-DEIGENSKILL_SIM=OFF); rebuild with -DEIGENSKILL_SIM=ON\n";
    return cli::kExitUsage;
  }
#endif
  for (const auto& c : subcommands) {
    CLI::App* s = app.add_subcommand(c.name, c.description);
    if (wanted == c.name) c.add(s);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "eigenskill: " << e.what() << " (see --help)\n";
    return cli::kExitUsage;
  } catch (const eigenskill::OptionError& e) {
    const std::string flag = cli::flag_for(e.field());
    std::cerr << "eigenskill: " << (flag.empty() ? std::string(e.what()) : flag + ": " + (e.what() + e.field().size() + 2)) << "\n";
    return cli::kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "eigenskill: " << e.what() << "\n";
    return cli::kExitUsage;
  }
  return cli::exit_code();
}
