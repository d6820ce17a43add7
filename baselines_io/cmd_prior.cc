// paw4d-import prior {megasam, sam, hunyuan3d, animer-plus, features} (docs/importers.md).
#include <memory>
#include <string>

#include "baselines_io/commands.h"
#include "baselines_io/common.h"
#include "baselines_io/priors.h"

namespace paw4d::io {

namespace {

// Options every prior importer shares.
void AddPriorCommon(CLI::App* cmd, PriorOptions& o, const std::string& input_help) {
  AddSourceOptions(cmd, o,
                   {input_help, "Priors directory to create or merge into", "Sequence name the prior belongs to",
                    "Optional PAW4D dataset directory: frame count and image size of the sequence",
                    "Image width in pixels the priors refer to (0 = dataset, else the source's)",
                    "Image height in pixels (0 = dataset, else the source's)",
                    "Regex for per-frame files, capture group 1 = frame number (empty = natural order)",
                    "Expected number of frames (-1 = from --dataset, or as found)"});
}

}  // namespace

void AddPriorCommands(CLI::App& app) {
  // ---- Priors ----
  auto* prior = app.add_subcommand("prior", "Import an external prior into a priors directory (docs/formats/priors.md)");
  prior->require_subcommand(1);
  {
    auto o = std::make_shared<PriorOptions>();
    auto* cmd = prior->add_subcommand("megasam", "MegaSaM final npz: cameras (arbitrary scale) and depth");
    AddPriorCommon(cmd, *o, "MegaSaM *_sgd_cvd_hr.npz (or *_droid.npz)");
    cmd->callback([o]() { ImportAtomically(*o, ImportMegasamPrior); });
  }
  {
    auto o = std::make_shared<SamOptions>();
    auto format = std::make_shared<std::string>(SamMaskFormatName(o->format));
    auto* cmd = prior->add_subcommand("sam", "SAM / SAM2 masks: PNGs, logits .npy or COCO RLE .json per frame");
    AddPriorCommon(cmd, *o, "Folder of per-frame mask files");
    cmd->add_option("--format", *format, "Mask file format")->check(CLI::IsMember({"auto", "png", "logits", "rle"}));
    cmd->add_option("--logit-threshold", o->logit_threshold, "Logits above this value are animal");
    cmd->add_option("--png-threshold", o->png_threshold, "PNG values above this (0..255) are animal")->check(CLI::Range(0, 254));
    cmd->add_option("--object-id", o->object_id, "PNG: the value of the animal's object id (-1 = use --png-threshold)");
    cmd->add_option("--object-index", o->object_index, "Logits/RLE with several masks: which one")->check(CLI::NonNegativeNumber);
    cmd->callback([o, format]() {
      o->format = ParseSamMaskFormat(*format);
      ImportAtomically(*o, ImportSamPrior);
    });
  }
  {
    auto o = std::make_shared<HunyuanOptions>();
    auto axes = std::make_shared<std::string>(SourceAxesName(o->axes));
    auto* cmd = prior->add_subcommand("hunyuan3d", "Hunyuan3D reference mesh (GLB/glTF/OBJ/PLY) with texture, axes converted");
    AddPriorCommon(cmd, *o, "Mesh file");
    cmd->add_option("--axes", *axes,
                    "Source axes: view (Hunyuan3D's own: glTF axes of the input view, +Y up, +Z towards the camera; "
                    "the heading is estimated from the shape), gltf (fixed map, right only for an animal facing the "
                    "camera) or toolkit (no conversion)")
        ->check(CLI::IsMember({"view", "gltf", "toolkit"}));
    cmd->add_option("--texture", o->texture, "Texture image overriding the one in the mesh file");
    cmd->callback([o, axes]() {
      o->axes = ParseSourceAxes(*axes);
      ImportAtomically(*o, ImportHunyuanPrior);
    });
  }
  {
    auto o = std::make_shared<PosePriorOptions>();
    auto* cmd = prior->add_subcommand("animer-plus", "AniMer+ per-frame parameter dumps as pose initialisation");
    AddPriorCommon(cmd, *o, "Folder of per-frame parameter .npz dumps (docs/importers.md)");
    cmd->add_option("--crop-focal", o->crop_focal, "Focal length (pixels) of the crop camera")->check(CLI::PositiveNumber);
    cmd->add_option("--crop-size", o->crop_size, "Network crop size in pixels")->check(CLI::PositiveNumber);
    cmd->add_option("--source-name", o->source, "Name recorded as the source");
    cmd->add_flag("--allow-missing", o->allow_missing,
                  "With --pattern: frames without a dump get valid = 0 (identity pose) instead of an error");
    cmd->callback([o]() { ImportAtomically(*o, ImportAnimerPosePrior); });
  }
  {
    auto o = std::make_shared<FeatureOptions>();
    auto layout = std::make_shared<std::string>(FeatureLayoutName(o->layout));
    auto* cmd = prior->add_subcommand("features", "Per-frame dense features (.npy (H,W,C) or (C,h,w)), e.g. DINOv2 / AnyUp");
    AddPriorCommon(cmd, *o, "Folder of per-frame feature .npy files");
    cmd->add_option("--layout", *layout, "Array layout of the source files")->check(CLI::IsMember({"auto", "hwc", "chw"}));
    cmd->add_option("--stride", o->stride, "Image pixels per feature cell (0 = image width / grid width)")->check(CLI::NonNegativeNumber);
    cmd->add_option("--name", o->name, "Feature name recorded as the source (e.g. dinov2-vitb14)");
    cmd->callback([o, layout]() {
      o->layout = ParseFeatureLayout(*layout);
      ImportAtomically(*o, ImportFeaturePrior);
    });
  }
}

}  // namespace paw4d::io
