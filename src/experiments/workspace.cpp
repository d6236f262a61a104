#include "workspace.hpp"

#include <cstdlib>
#include <filesystem>

namespace eigenskill::experiments::detail {
namespace fs = std::filesystem;

Workspace::Workspace(const std::string& out, const std::string& name) {
  if (!out.empty()) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec || !fs::is_directory(out)) throw Error("experiment " + name + ": cannot create the folder '" + out + "'");
    dir_ = out;
    return;
  }
  std::string tmpl = (fs::temp_directory_path() / ("eigenskill_" + name + "_XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) throw Error("experiment " + name + ": cannot create a temporary folder in " +
                                           fs::temp_directory_path().string());
  dir_ = tmpl;
  temporary_ = true;
}

Workspace::~Workspace() {
  if (!temporary_) return;
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

std::string Workspace::path(const std::string& file) const { return (fs::path(dir_) / file).string(); }

namespace {
// The design c into the workspace's <scenario>_<suffix> (the workspace is the experiment's own: overwritten)
std::string record(const Workspace& ws, sim::ScenarioCell& cell, sim::CollectOptions c, const std::string& suffix,
                   const std::string& stage, const ProgressFn& progress) {
  const std::string data = ws.path(to_string(cell.scenario()) + "_" + suffix);
  c.overwrite = true;
  sim::collect(cell, c, data, [&](std::size_t d, std::size_t t) {
    if (progress) progress({stage, d, t});
  });
  return data;
}
}  // namespace

std::string Workspace::collect(sim::ScenarioCell& cell, const std::vector<int>& grid, const ProgressFn& progress,
                               const std::vector<sim::CollectOptions::Grid>& more, int samples, int check_frames) const {
  sim::CollectOptions c;
  c.check_frames = check_frames;
  c.grid = grid;
  c.more_grids = more;
  c.samples = samples;
  return record(*this, cell, c, "data", "collect", progress);
}

std::string Workspace::collect_offgrid(sim::ScenarioCell& cell, int samples, std::uint64_t seed,
                                       const ProgressFn& progress) const {
  sim::CollectOptions c;
  c.kind = DesignKind::random;
  c.samples = samples;
  c.seed = seed;
  c.check_frames = 0;
  return record(*this, cell, c, "offgrid", "collect off-grid", progress);
}

}  // namespace eigenskill::experiments::detail
