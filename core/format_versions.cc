#include "core/format_versions.h"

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
      {"protocol", "evaluation protocol", kProtocolVersion},
  };
  return versions;
}

}  // namespace paw4d
