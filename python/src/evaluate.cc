// The evaluation protocol from Python: paw4d-eval's Evaluate (results.json as a dict, the same
// JSON text parsed by Python's json module, so every number is the CLI's to the last digit) and
// paw4d-eval check's CheckPrediction.
#include <optional>

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "core/errors.h"
#include "core/fs.h"
#include "eval/evaluate.h"
#include "formats/prediction.h"
#include "python/src/bindings.h"

namespace paw4d::python {

namespace py = pybind11;

namespace {

using py::arg;

// Returns (results.json text, per-frame CSV text or None).
py::tuple EvaluateText(const eval::EvalOptions& options, bool want_csv) {
  std::string csv, text;
  {
    py::gil_scoped_release release;
    text = eval::Evaluate(options, want_csv ? &csv : nullptr).dump(2);
  }
  return py::make_tuple(text, want_csv ? py::object(py::str(csv)) : py::object(py::none()));
}

std::vector<std::string> CheckPredictionDir(const fs::path& pred, const std::optional<fs::path>& gt) {
  py::gil_scoped_release release;
  return formats::CheckPrediction(pred, gt);
}

}  // namespace

void RegisterEval(py::module_& m) {
  py::class_<eval::EvalOptions>(m, "_EvalOptions")
      .def(py::init<>())
      .def_readwrite("pred_dir", &eval::EvalOptions::pred_dir)
      .def_readwrite("gt_dir", &eval::EvalOptions::gt_dir)
      // Enum-like options are set as their CLI strings and parsed once (UsageError otherwise).
      .def_property(
          "split", [](const eval::EvalOptions& o) { return std::string(eval::SplitName(o.split)); },
          [](eval::EvalOptions& o, const std::string& v) { o.split = eval::ParseSplit(v); })
      .def_readwrite("sequences", &eval::EvalOptions::sequences)
      .def_property(
          "align", [](const eval::EvalOptions& o) { return std::string(eval::FrameAlignName(o.align)); },
          [](eval::EvalOptions& o, const std::string& v) { o.align = eval::ParseFrameAlign(v); })
      .def_property(
          "world_align", [](const eval::EvalOptions& o) { return std::string(eval::WorldAlignName(o.world_align)); },
          [](eval::EvalOptions& o, const std::string& v) { o.world_align = eval::ParseWorldAlign(v); })
      .def_readwrite("align_frames", &eval::EvalOptions::align_frames)
      .def_property(
          "traj_align", [](const eval::EvalOptions& o) { return std::string(eval::AlignModeName(o.traj_align)); },
          [](eval::EvalOptions& o, const std::string& v) { o.traj_align = eval::ParseAlignMode(v); })
      .def_readwrite("samples", &eval::EvalOptions::samples)
      .def_readwrite("seed", &eval::EvalOptions::seed)
      .def_readwrite("voxel_rel", &eval::EvalOptions::voxel_rel)
      .def_readwrite("voxel_size", &eval::EvalOptions::voxel_size)
      .def_readwrite("allow_missing", &eval::EvalOptions::allow_missing)
      .def_readwrite("threads", &eval::EvalOptions::threads);
  m.def("_evaluate", &EvaluateText, arg("options"), arg("want_csv"));
  m.def("_check_prediction", &CheckPredictionDir, arg("pred"), arg("gt") = py::none());
}

}  // namespace paw4d::python
