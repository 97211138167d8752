// hmcrad error RESULT.h5 --reference REF.h5: the README's error metric of a result against a reference.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"

namespace hmcrad::cli {

namespace {

struct ErrorArgs {
  std::string result, reference;
  int sample_depth = 8;
  bool csv = false;
};

void print_table(const ErrorArgs& a, const ErrorReport& constant, const ErrorReport& interpolated, double noise) {
  if (a.csv) {
    std::printf("representation,R,G,B,combined\n");
    for (auto [name, e] : {std::pair{"constant", constant}, std::pair{"interpolated", interpolated}})
      std::printf("%s,%.9g,%.9g,%.9g,%.9g\n", name, e.channel[0], e.channel[1], e.channel[2], e.combined);
    return;
  }
  std::printf("error of %s against %s\n(relative RMS of radiosity, area-weighted over all diffuse surfaces)\n",
              a.result.c_str(), a.reference.c_str());
  std::printf("%-14s %10s %10s %10s %10s\n", "", "R", "G", "B", "combined");
  for (auto [name, e] : {std::pair{"constant", constant}, std::pair{"interpolated", interpolated}})
    std::printf("%-14s %10.5f %10.5f %10.5f %10.5f\n", name, e.channel[0], e.channel[1], e.channel[2], e.combined);
  if (noise >= 0) std::printf("reference noise (two independent halves): %.5f\n", noise);
}

}  // namespace

void add_error(CLI::App& app, Action& action) {
  auto args = std::make_shared<ErrorArgs>();
  CLI::App* cmd = app.add_subcommand("error", "Relative RMS radiosity error of a result against a reference.");
  cmd->add_option("result", args->result, "Result file (HDF5)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--reference,-r", args->reference, "Reference result (hmcrad reference), or 'closed-form' for open-floor")
      ->required()
      ->check(CLI::ExistingFile | CLI::IsMember({"closed-form"}));
  cmd->add_option("--sample-depth", args->sample_depth, "Integrate on 2^D x 2^D midpoints per patch")
      ->check(CLI::Range(2, 11))
      ->capture_default_str();
  cmd->add_flag("--csv", args->csv, "Machine-readable output");
  cmd->footer("Error = sqrt(area-weighted mean of (B - B_ref)^2) / area-weighted mean of B_ref, per channel;\n"
              "'combined' pools the three channels. See README, 'The error metric'.");
  cmd->callback([&action, args] {
    action = [args]() -> int {
      const Solution result = Solution::load(args->result);
      std::unique_ptr<Solution> ref;
      RadiosityField field;
      if (args->reference == "closed-form") {
        require_closed_form_exact(result.scene(), args->result);
        field = closed_form_field(result.scene());
      } else {
        ref = std::make_unique<Solution>(Solution::load(args->reference));
        if (ref->scene().patches.size() != result.scene().patches.size())
          throw InputError(args->reference + ": the reference is of another scene (its patches differ)");
        field = field_of(*ref, false);
      }
      const ReferenceSamples samples(result.scene(), field, args->sample_depth);
      print_table(*args, samples.error(field_of(result, false)), samples.error(field_of(result, true)),
                  ref ? ref->meta().reference_noise : -1);
      return 0;
    };
  });
}

}  // namespace hmcrad::cli
