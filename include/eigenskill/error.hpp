// eigenskill/error.hpp — how the library reports failure (Ceres' contract, STYLE.md).
//
// Offline work (I/O, training, experiments) throws an eigenskill::Error whose message names the
// input and the fix; option structs have check() so a caller can validate before any work; every
// summary of an offline computation says why it stopped (Termination + message). The online
// per-frame call (SkillModel::predict) never throws: it returns a status.
#pragma once

#include "eigenskill/export.hpp"

#include <stdexcept>
#include <string>

namespace eigenskill {

// Base of every exception the library throws.
class EIGENSKILL_EXPORT Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An option or argument is invalid. field() names it as in the options struct
// ("SkillOptions.basis", "TrainingOptions.smoothness"), so a front end can name its own flag.
class EIGENSKILL_EXPORT OptionError : public Error {
 public:
  OptionError(std::string field, const std::string& why) : Error(field + ": " + why), field_(std::move(field)) {}
  const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

class EIGENSKILL_EXPORT ImageError : public Error {  // an image file or image geometry; names the file or argument
 public:
  using Error::Error;
};
class EIGENSKILL_EXPORT DatasetError : public Error {  // a dataset folder or CSV; names the file, row and column
 public:
  using Error::Error;
};
class EIGENSKILL_EXPORT ModelFileError : public Error {  // a model file; names the file and the field
 public:
  using Error::Error;
};
class EIGENSKILL_EXPORT NumericalError : public Error {  // a computation failed or produced NaN/Inf
 public:
  using Error::Error;
};
class EIGENSKILL_EXPORT SimError : public Error {  // the simulated cell: scene, camera, body, sensors, renderer
 public:
  using Error::Error;
};

// Why an offline computation stopped (Ceres' TerminationType).
enum class Termination {
  converged,        // the tolerance was reached
  iteration_limit,  // the iteration cap was hit before the tolerance: the result may be inaccurate
  completed,        // a fixed amount of work was done (epochs, passes); no convergence test
};
EIGENSKILL_EXPORT std::string to_string(Termination t);

}  // namespace eigenskill
