// paw4d-import dataset pferd: a real-data benchmark from PFERD's own folder layout
// (baselines_io/pferd.h, docs/evaluation.md "PFERD").
#include <cstdio>
#include <memory>
#include <string>

#include "baselines_io/commands.h"
#include "baselines_io/pferd.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/staged_dir.h"
#include "model/model.h"

namespace paw4d::io {

namespace {

struct JointMapOptions {
  fs::path from, to, out;
  double max_distance = 0.05;
};

// Prints (or writes) {"joint_layout": "custom", "joint_map": [[from, to], ...]} for a prediction
// manifest: e.g. SMAL-35 predictions scored against PFERD's hSMAL-36 joints.
void RunJointMap(const JointMapOptions& o) {
  const model::ArticulatedModel from = model::LoadModel(o.from), to = model::LoadModel(o.to);
  const MatX3d from_joints = model::Forward(from, model::ModelParams::Zero(from)).joints;
  const MatX3d to_joints = model::Forward(to, model::ModelParams::Zero(to)).joints;
  const auto pairs = JointMapByRestPose(from_joints, from.v_template, to_joints, to.v_template, o.max_distance);
  Json map = Json::array();
  for (auto [a, b] : pairs) map.push_back({a, b});
  Json out = {{"joint_layout", "custom"},
              {"joint_map", map},
              {"from", {{"file", o.from.filename().string()}, {"joints", from.num_joints()}}},
              {"to", {{"file", o.to.filename().string()}, {"joints", to.num_joints()}}},
              {"method", fmt::format("mutual nearest rest joints within {} body lengths", o.max_distance)}};
  if (o.out.empty()) {
    std::printf("%s\n", out.dump(1).c_str());
  } else {
    WriteJson(o.out, out);
  }
  LogInfo("{} of {} joints of {} paired with {}", pairs.size(), from.num_joints(), o.from.string(), o.to.string());
}

void AddJointMapCommand(CLI::App& dataset) {
  auto o = std::make_shared<JointMapOptions>();
  auto* cmd = dataset.add_subcommand(
      "joint-map", "Joint correspondence of two SMAL-family models from their rest poses (e.g. SMAL-35 → hSMAL-36 "
                   "for PFERD's PA-MPJPE), as a prediction manifest's joint_map");
  cmd->add_option("--from", o->from, "Model of the predictions (.npz), e.g. a converted SMAL")->required();
  cmd->add_option("--to", o->to, "Model of the ground truth (.npz), e.g. your converted hSMAL")->required();
  cmd->add_option("--max-distance", o->max_distance, "Largest pairing distance in body lengths")
      ->default_val(0.05)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out,-o", o->out, "Write the JSON here (default: stdout)");
  cmd->callback([o]() { RunJointMap(*o); });
}

}  // namespace

void AddDatasetCommands(CLI::App& app) {
  auto* dataset = app.add_subcommand("dataset", "Convert an external dataset into a PAW4D dataset (docs/formats/dataset.md)");
  dataset->require_subcommand(1);
  auto o = std::make_shared<PferdOptions>();
  auto protocol = std::make_shared<std::string>();  // empty: the --video names
  auto* cmd = dataset->add_subcommand(
      "pferd", "PFERD (real horse videos, hSMAL motion-capture fits) from its own layout: undistorted frames, masks, "
               "pinhole cameras, GT meshes and joints posed with your converted hSMAL");
  cmd->add_option("--pferd", o->root, "PFERD folder holding ID_1 .. ID_5 (CAM_DATA, MODEL_DATA, VIDEO_DATA, ...)")
      ->required();
  cmd->add_option("--model", o->model, "Your hSMAL converted with scripts/convert_smal_pkl.py (36 joints)")->required();
  cmd->add_option("--out,-o", o->out, "New dataset folder")->required();
  cmd->add_option("--video", o->videos, "Video <trial>_<camcode> to convert, e.g. 20201128_ID_2_0010_Miqus_65_20715 "
                                         "(repeatable; or --protocol)");
  cmd->add_option("--protocol", *protocol,
                  "paper: the seeded choice of --count videos covering all five horses; dessie: DESSIE's five "
                  "evaluation clips")
      ->check(CLI::IsMember({"paper", "dessie"}));
  cmd->add_option("--seed", o->seed, "Seed of the paper protocol's choice")->default_val(2024);
  cmd->add_option("--count", o->protocol_count, "Videos in the paper protocol")->default_val(26)->check(CLI::PositiveNumber);
  cmd->add_flag("!--no-undistort", o->undistort,
                "Keep the distorted frames (the cameras are then only approximately pinhole)");
  cmd->add_flag("--allow-missing", o->allow_missing,
                "Keep frames whose mocap frame has no hSMAL fit (listed in meta.json capture.missing_frames)");
  cmd->add_option("--mocap-rate", o->mocap_rate, "Rate of the hSMAL fits in Hz")->default_val(240.0);
  cmd->add_option("--max-frames", o->max_frames, "At most this many frames per video (-1 = all)")->default_val(-1);
  cmd->callback([o, protocol]() {
    o->protocol = protocol->empty() ? PferdProtocol::kVideos : ParsePferdProtocol(*protocol);
    // The dataset folder appears whole or not at all (a staging folder renamed on success).
    PferdSummary s;
    WriteDirectoryAtomic(o->out, /*start_from_target=*/true, [&](const fs::path& staging) {
      PferdOptions staged = *o;
      staged.out = staging;
      s = ConvertPferd(staged);
    });
    LogInfo("wrote {}: {} sequences, {} frames", o->out.string(), s.sequences.size(), s.frames);
  });
  AddJointMapCommand(*dataset);
}

}  // namespace paw4d::io
