// Pose-parameter files (`paw4d.model_params`, docs/formats/model.md "SMAL fits"): one fit's
// betas, axis-angle pose and translation, as scripts/convert_smal_pkl.py --fit writes them.
#include <cmath>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/npy.h"
#include "model/params_io.h"

namespace paw4d::model {
namespace {

std::vector<double> FiniteValues(const NpzArchive& archive, const std::string& key, const std::string& file) {
  const auto it = archive.find(key);
  if (it == archive.end())
    throw FormatError(file, fmt::format("missing array '{}'", key),
                      "expected betas, pose (J, 3) and trans (3,): convert a SMAL fit with "
                      "scripts/convert_smal_pkl.py --fit");
  std::vector<double> values = it->second.ToDoubles();
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      throw FormatError(file, fmt::format("array '{}' contains NaN or infinity (element {})", key, i));
  return values;
}

}  // namespace

ModelParams LoadModelParams(const fs::path& path, const ArticulatedModel& model) {
  const std::string file = path.string();
  const NpzArchive archive = ReadNpz(path);
  const std::vector<double> betas = FiniteValues(archive, "betas", file);
  const std::vector<double> pose = FiniteValues(archive, "pose", file);
  ModelParams params = ModelParams::Zero(model);
  if (static_cast<int>(betas.size()) > model.num_betas())
    throw FormatError(file,
                      fmt::format("{} shape coefficients for a model with {}", betas.size(), model.num_betas()),
                      "pose it with the model the fit was made with");
  for (size_t b = 0; b < betas.size(); ++b) params.betas(static_cast<int>(b)) = betas[b];  // the rest stay 0
  if (pose.size() != 3 * static_cast<size_t>(model.num_joints()))
    throw FormatError(file,
                      fmt::format("pose has {} values ({} joints), the model has {} joints", pose.size(),
                                  pose.size() / 3.0, model.num_joints()),
                      "a fit of SMAL CVPR 2017 has 33 joints, of the 35-joint SMAL / SMAL+ 35, of hSMAL 36: pose it "
                      "with the model it was made with");
  for (int k = 0; k < model.num_joints(); ++k)
    for (int c = 0; c < 3; ++c) params.pose(k, c) = pose[3 * k + c];
  if (archive.count("trans")) {
    const std::vector<double> trans = FiniteValues(archive, "trans", file);
    if (trans.size() != 3) throw FormatError(file, fmt::format("trans has {} values, expected 3", trans.size()));
    params.translation = Vec3d(trans[0], trans[1], trans[2]);
  }
  return params;
}

}  // namespace paw4d::model
