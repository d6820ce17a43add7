// paw4d-import animer, animer-plus, genzoo, 3dfauna, 4dfauna, orma (docs/importers.md).
#include <memory>

#include "baselines_io/commands.h"
#include "baselines_io/common.h"
#include "baselines_io/methods.h"

namespace paw4d::io {

namespace {

// Options every method importer shares.
void AddCommon(CLI::App* cmd, ImportOptions& o, const std::string& input_help) {
  AddSourceOptions(cmd, o,
                   {input_help, "Prediction directory to create or add the sequence to",
                    "Dataset sequence name the files belong to (e.g. foxAB1_walk_follow)",
                    "Optional PAW4D dataset directory: frame count, image size and (with --gt-placement) GT cameras",
                    "Full image width in pixels (0 = from --dataset or the input)",
                    "Full image height in pixels (0 = from --dataset or the input)",
                    "Regex matching whole file names, capture group 1 = frame number (empty = the importer's default "
                    "files in natural order, file k = frame k)",
                    "Expected number of frames (-1 = from --dataset, or as found); a missing or extra frame is an error"});
  cmd->add_option("--method-name", o.method_name, "Method name for the manifest (empty = the importer's default)");
  cmd->add_option("--method-version", o.method_version, "Method version / commit for the manifest (free text)");
  cmd->add_flag("--gt-placement", o.gt_placement,
                "Write the GT world_from_camera into cameras.json so camera-frame meshes are placed in the world "
                "(marks uses_gt_cameras = true; needs --dataset)");
}

}  // namespace

void AddMethodCommands(CLI::App& app) {
  // ---- AniMer / AniMer+ ----
  for (bool plus : {false, true}) {
    auto o = std::make_shared<AnimerOptions>();
    o->plus = plus;
    auto* cmd = app.add_subcommand(plus ? "animer-plus" : "animer",
                                   plus ? "Import AniMer+ OBJs or parameter dumps (mammals, SMAL output)"
                                        : "Import AniMer OBJs (demo --save_mesh) or parameter dumps (docs/importers.md)");
    AddCommon(cmd, *o, "Folder of per-frame OBJs ({img}_{n}.obj) or, with --model, of per-frame parameter .npz dumps");
    cmd->add_option("--model", o->model,
                    "Converted SMAL npz (docs/formats/model.md) for parameter dumps; empty = OBJ mode");
    cmd->add_option("--detection", o->detection, "OBJ mode: detection index n of {img}_{n}.obj to import")->check(CLI::NonNegativeNumber);
    cmd->add_option("--focal-length", o->focal_length,
                    "OBJ mode: full-image focal length in pixels (0 = AniMer's 1000/256 * max(W, H))")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--crop-focal", o->crop_focal, "Parameter mode: focal length (pixels) of the crop camera")->check(CLI::PositiveNumber);
    cmd->add_option("--crop-size", o->crop_size, "Parameter mode: network crop size in pixels")->check(CLI::PositiveNumber);
    cmd->callback([o]() { ImportAtomically(*o, ImportAnimer); });
  }
  // ---- GenZoo ----
  {
    auto o = std::make_shared<GenzooOptions>();
    auto* cmd = app.add_subcommand("genzoo", "Import GenZoo per-image npz (orthographic camera) with OBJ faces");
    AddCommon(cmd, *o, "GenZoo output folder (with data/ and obj/) or a folder of {stem}.npz");
    cmd->add_option("--model", o->model, "SMAL+ model npz, used for faces when no OBJ is next to the npz");
    cmd->add_option("--boxes", o->boxes, "Crop boxes (file with one 'x0 y0 w h' row per frame, or folder of *_box.txt) "
                                         "mapping GenZoo's input crops to the full frame; empty = the input is the full frame");
    cmd->add_option("--input-size", o->input_size, "GenZoo input size S in pixels (0 = estimated from vertices_2d)")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--ortho-distance-ratio", o->ortho_distance_ratio,
                    "Distance of the perspective camera replacing the orthographic one, in mesh sizes (projection error "
                    "< 1/ratio of the offset from the crop centre)")
        ->check(CLI::Range(10.0, 1e6));
    cmd->callback([o]() { ImportAtomically(*o, ImportGenzoo); });
  }
  // ---- 3D-Fauna ----
  {
    auto o = std::make_shared<FaunaOptions>();
    auto* cmd = app.add_subcommand("3dfauna", "Import 3D-Fauna {prefix}_mesh.obj + _pose.txt, crop boxes to the full frame");
    AddCommon(cmd, *o, "3D-Fauna results folder with *_mesh.obj and *_pose.txt");
    cmd->add_option("--boxes", o->boxes, "3D-Fauna *_box.txt folder or a file with one box row per frame (empty = whole image)");
    cmd->add_option("--fov-deg", o->fov_deg, "Crop camera field of view in degrees")->check(CLI::Range(1.0, 170.0));
    cmd->add_option("--cam-z-offset", o->cam_z_offset, "3D-Fauna cam_pos_z_offset (units of its object frame)");
    cmd->add_option("--crop-size", o->crop_size, "Network crop size in pixels")->check(CLI::PositiveNumber);
    cmd->callback([o]() { ImportAtomically(*o, Import3dFauna); });
  }
  // ---- 4D-Fauna ----
  {
    auto o = std::make_shared<FourDFaunaOptions>();
    auto* cmd = app.add_subcommand("4dfauna", "Import 4D-Fauna meshes; camera fitted (DLT) from the NDC eval_aux files");
    AddCommon(cmd, *o, "4D-Fauna results folder with *_mesh_4dfauna.obj and *_eval_aux_4dfauna.txt");
    cmd->add_option("--metadata-dir", o->metadata_dir, "Folder of {id}_metadata.json (crop_box_xyxy); empty = --input");
    cmd->add_option("--max-fit-error", o->max_fit_error_px, "Largest RMS reprojection error (pixels) of a fitted camera")
        ->check(CLI::PositiveNumber);
    cmd->callback([o]() { ImportAtomically(*o, Import4dFauna); });
  }
  // ---- ORMA ----
  {
    auto o = std::make_shared<ImportOptions>();
    auto* cmd = app.add_subcommand("orma", "Identity import of a paw4d-recon prediction directory (validate and copy)");
    cmd->add_option("--input,-i", o->input, "Prediction directory written by paw4d-recon")->required();
    cmd->add_option("--out,-o", o->out, "Prediction directory to write")->required();
    cmd->add_option("--seq", o->seq, "Only this sequence (empty = all)");
    cmd->add_option("--dataset", o->dataset, "Optional dataset: checks each sequence's frame count");
    cmd->add_option("--method-name", o->method_name, "Override the method name (empty = keep)");
    cmd->add_option("--method-version", o->method_version, "Override the method version (empty = keep)");
    cmd->callback([o]() { ImportAtomically(*o, ImportOrma); });
  }
}

}  // namespace paw4d::io
