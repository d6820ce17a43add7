#pragma once
// One fit's pose parameters on disk (`paw4d.model_params` npz, docs/formats/model.md "SMAL fits"),
// as scripts/convert_smal_pkl.py --fit writes them from a SMAL fit pickle.
#include "core/fs.h"
#include "model/model.h"

namespace paw4d::model {

// betas (B' ≤ B, zero-padded), pose (J, 3) axis-angle radians, optional trans (3) for `model`.
// FormatError naming the file when an array is missing, not finite, or does not fit the model.
ModelParams LoadModelParams(const fs::path& path, const ArticulatedModel& model);

}  // namespace paw4d::model
