// hmcrad probe RESULT.h5 --points POINTS.csv: the solution's irradiance and radiosity at world points.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "hmcrad/probe.hpp"

namespace hmcrad::cli {

namespace {

struct ProbeArgs {
  std::string result, points;
  bool interpolate = false;
  std::string estimator = "levels";
};

}  // namespace

void add_probe(CLI::App& app, Action& action) {
  auto args = std::make_shared<ProbeArgs>();
  CLI::App* cmd = app.add_subcommand("probe", "Irradiance and radiosity of a result at world points (CSV to stdout).");
  cmd->add_option("result", args->result, "Result file (HDF5) written by 'hmcrad run'")->required()->check(CLI::ExistingFile);
  cmd->add_option("--points,-p", args->points, "CSV file whose header has x, y, z columns (others are ignored)")
      ->required();
  cmd->add_flag("--interpolate", args->interpolate, "Interpolated (T-vertex-free) values instead of constant leaves");
  cmd->add_option("--estimator", args->estimator,
                  "levels: each point's coarsest level consistent with the finer ones (default); "
                  "leaves: each leaf's own fit (docs/criteria.md)")
      ->check(CLI::IsMember({"levels", "leaves"}));
  cmd->footer("Each point must lie on a patch: within 0.1 mm of its plane and inside it; where several do, the\n"
              "nearest. Output columns: x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b (irradiance and radiosity, W/m^2).\n"
              "On any bad line nothing is written to stdout and the error names POINTS.csv:LINE (exit 2).");
  cmd->callback([&action, args] {
    action = [args]() -> int {
      const std::vector<ProbePoint> points = read_points_csv(args->points);
      const Solution solution = Solution::load(args->result, parse_estimator(args->estimator));
      // Everything is computed before anything is printed: a failing point leaves stdout empty.
      const std::string table = probe_csv(solution, probe(solution, points, args->interpolate, args->points));
      std::fwrite(table.data(), 1, table.size(), stdout);
      return std::fflush(stdout) == 0 ? 0 : 1;
    };
  });
}

}  // namespace hmcrad::cli
