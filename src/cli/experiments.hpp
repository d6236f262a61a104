// Internal to the command: the paper's experiments, end to end.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace eigenskill::cli {

struct Fig3Options {
  int basis = 11;
  int epochs = 2000;
  bool batch = false;
  std::vector<int> sweep = {7, 9, 11, 15, 21};
  std::string out;  // folder for fig3.csv / fig3.json; empty: none
};
nlohmann::json experiment_fig3(const Fig3Options& o);
void print_fig3(const nlohmann::json& j);

struct Table1Options {
  int trials = 6;          // start poses per direction
  double magnitude = 3.0;  // start displacement [mm]
  int train_grid = 20;     // 20×20 = 400 training images (§5.3)
  std::uint64_t seed = 1;
  std::string out;         // folder for table1.json, datasets, models, traces
  bool quick = false;      // fewer trials and a smaller grid (tests)
};
nlohmann::json experiment_table1(const Table1Options& o);
void print_table1(const nlohmann::json& j);

struct GraspOptions {
  int trials = 10;
  std::uint64_t seed = 1;
  std::string out;
  bool quick = false;
};
nlohmann::json experiment_grasp(const GraspOptions& o);
void print_grasp(const nlohmann::json& j);

}  // namespace eigenskill::cli
