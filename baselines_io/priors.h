#pragma once
// Importers of external priors into a priors directory (docs/formats/priors.md). Each call
// imports one kind for one sequence and merges it into PRIORS/manifest.json.
#include <string>

#include <opencv2/core.hpp>

#include "baselines_io/common.h"

namespace paw4d::io {

struct PriorOptions {
  fs::path input;             // source file or folder (per kind)
  fs::path out;               // priors directory
  std::string seq;            // sequence name
  fs::path dataset;           // optional: frame count and image size of the sequence
  int width = 0, height = 0;  // image size the priors refer to (0: dataset, else the source's)
  FrameMatchOptions frames;

  virtual ~PriorOptions() = default;
  // UsageError naming the option; each importer calls it first (its kind's Check, virtual).
  virtual void Check() const;
};

// How `paw4d-import prior sam` masks are stored (--format); kAuto decides by the file extensions.
enum class SamMaskFormat { kAuto, kPng, kLogits, kRle };
SamMaskFormat ParseSamMaskFormat(const std::string& text);  // "auto" | "png" | "logits" | "rle"; UsageError otherwise
const char* SamMaskFormatName(SamMaskFormat format);

// The axes of a `paw4d-import prior hunyuan3d` mesh (--axes).
enum class SourceAxes { kView, kGltf, kToolkit };
SourceAxes ParseSourceAxes(const std::string& text);  // "view" | "gltf" | "toolkit"; UsageError otherwise
const char* SourceAxesName(SourceAxes axes);

// The array layout of `paw4d-import prior features` files (--layout); kAuto decides by the image's aspect.
enum class FeatureLayout { kAuto, kHwc, kChw };
FeatureLayout ParseFeatureLayout(const std::string& text);  // "auto" | "hwc" | "chw"; UsageError otherwise
const char* FeatureLayoutName(FeatureLayout layout);

// MegaSaM `*_sgd_cvd_hr.npz` (or `*_droid.npz`): images (T,H,W,3), depths (T,H,W) float16/32,
// intrinsic (3,3) at H×W in pixel-index coordinates (as MegaSaM's cvd_opt.py uses it),
// cam_c2w (T,4,4) OpenCV camera-to-world. Writes cameras.json (K at the image size: resized with
// Intrinsics::Resized from MegaSaM's uncropped resize of the image, int(W·r)×int(H·r) with
// r = √(384·512/(W·H)), when the stored size is that cropped to multiples of 8; else from the
// stored size) and depth/*.exr at the stored resolution, scale recorded as "arbitrary".
void ImportMegasamPrior(const PriorOptions& options);

// SAM / SAM2 masks: a folder of per-frame PNGs (value > png_threshold is animal, or == object_id
// when object_id ≥ 0), of logits .npy ((H,W), (1,H,W) or (N,H,W) with object_index; logit >
// logit_threshold) or of COCO RLE .json (an RLE {size, counts}, an annotation with
// "segmentation", or a list of those: object_index). `format` "auto" decides by extension.
struct SamOptions : PriorOptions {
  SamMaskFormat format = SamMaskFormat::kAuto;
  double logit_threshold = 0.0;
  int png_threshold = 127;
  int object_id = -1;
  int object_index = 0;
  void Check() const override;
};
void ImportSamPrior(const SamOptions& options);

// COCO RLE (column-major runs starting with background) → CV_8UC1 0/255 of size h×w. `counts`
// is either the compressed string of pycocotools or a list of run lengths.
cv::Mat DecodeCocoRle(const Json& rle, const std::string& context);

// Hunyuan3D reference mesh (GLB/glTF/OBJ/PLY): axes converted to the toolkit's (x forward,
// y left, z up) with `axes` "gltf" (R below) or "toolkit" (none); base-colour texture sampled
// into vertex colours and kept with a UV OBJ. `texture` overrides the texture file.
// --axes: "view" (Hunyuan3D's real output: glTF axes of the input view, heading estimated from the
// shape, baselines_io/hunyuan.h), "gltf" (the fixed glTF map below: right only when the animal
// faced the input camera), "toolkit" (no change).
struct HunyuanOptions : PriorOptions {
  SourceAxes axes = SourceAxes::kView;
  fs::path texture;
  void Check() const override;
};
Mat3d ToolkitFromGltfAxes();  // [[0,0,1],[1,0,0],[0,1,0]]: glTF +Z → x, +X → y, +Y → z
void ImportHunyuanPrior(const HunyuanOptions& options);

// AniMer+ per-frame parameter dumps (the AniMer importer's npz) → pose_init.npz. With
// `allow_missing` (needs --pattern) frames without a dump get valid = 0, zero pose and
// translation.
struct PosePriorOptions : PriorOptions {
  bool allow_missing = false;
  double crop_focal = 1000, crop_size = 256;
  std::string source = "animer-plus";
  void Check() const override;
};
void ImportAnimerPosePrior(const PosePriorOptions& options);

// Per-frame dense features (.npy, (H,W,C) or (C,h,w), float16/32/64) → features/*.npy (h,w,C)
// float32 with the stride.
struct FeatureOptions : PriorOptions {
  FeatureLayout layout = FeatureLayout::kAuto;
  double stride = 0;            // image pixels per cell; 0 = image_width / grid_width
  std::string name = "dino";    // recorded as the source
  void Check() const override;
};
void ImportFeaturePrior(const FeatureOptions& options);

}  // namespace paw4d::io
