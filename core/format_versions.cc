#include "core/format_versions.h"

#include <fmt/format.h>

#include "core/version.h"

namespace paw4d {

const std::vector<FormatVersion>& FormatVersions() {
  static const std::vector<FormatVersion> versions = {
      {"cameras", "cameras", kCamerasFormatVersion},
      {"model", "model", kModelFormatVersion},
      {"dataset", "dataset", kDatasetFormatVersion},
      {"prediction", "prediction", kPredictionFormatVersion},
      {"priors", "priors", kPriorsFormatVersion},
      {"results", "results", kResultsFormatVersion},
      {"plan", "plan", kPlanFormatVersion},
      {"species_table", "species table", kSpeciesTableFormatVersion},
      {"animals", "animals", kAnimalsFormatVersion},
      {"animals_generator", "animal generator", kAnimalsGeneratorVersion},
      {"blender_job", "Blender job", kBlenderJobFormatVersion},
      {"shape_report", "shape report", kShapeReportFormatVersion},
      {"leaderboard", "leaderboard", kLeaderboardFormatVersion},
      {"joint_regressor", "joint regressor", kJointRegressorFormatVersion},
      {"protocol", "evaluation protocol", kProtocolVersion},
  };
  return versions;
}

std::string VersionText(const std::string& tool_name) {
  std::string formats;
  for (const FormatVersion& f : FormatVersions())
    formats += fmt::format("{}{} {}", formats.empty() ? "" : ", ", f.label, f.version);
  return fmt::format("{} {} (git {})\nformats: {}; reads {}\n", tool_name, ToolkitVersion(), GitHash(), formats,
                     kAnimeFormat);
}

}  // namespace paw4d
