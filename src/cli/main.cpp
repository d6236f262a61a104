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
  cli::register_sim(app);
  cli::register_train(app);
  cli::register_predict(app);
  cli::register_evaluate(app);
  cli::register_inspect(app);
  cli::register_servo(app);
  cli::register_experiment(app);
  cli::register_report(app);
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
