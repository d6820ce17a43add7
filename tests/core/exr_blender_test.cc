// Reads a multilayer EXR rendered by the real Blender (Cycles, File Output node in
// OPEN_EXR_MULTILAYER mode, as paw4d-gen renders depth and object index): channel names
// "Depth.V" / "IndexOB.V", and the analytic footprint of a plane under a known camera.
// Skipped when Blender is not installed (PAW4D_BLENDER empty).
#include <algorithm>
#include <fstream>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/image.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::EnvOr;
using testing::RunCommand;
using testing::TempDir;

// A 2×2 m plane at z = 0 (pass_index 1) seen from (0, 0, 5) looking down −Z; 32×24 pixels,
// 50 mm lens on a 36 mm sensor (sensor fit horizontal), Cycles with 1 sample.
constexpr const char* kScript = R"PY(
import sys
import bpy
out_dir = sys.argv[sys.argv.index('--') + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.engine = 'CYCLES'
scene.cycles.device = 'CPU'
scene.cycles.samples = 1
scene.cycles.use_denoising = False
scene.render.resolution_x = 32
scene.render.resolution_y = 24
scene.render.resolution_percentage = 100
bpy.ops.mesh.primitive_plane_add(size=2, location=(0, 0, 0))
bpy.context.object.pass_index = 1
cam_data = bpy.data.cameras.new('cam')
cam_data.lens = 50
cam_data.sensor_width = 36
cam_data.sensor_fit = 'HORIZONTAL'
cam = bpy.data.objects.new('cam', cam_data)
scene.collection.objects.link(cam)
cam.location = (0, 0, 5)
scene.camera = cam
layer = scene.view_layers[0]
layer.use_pass_z = True
layer.use_pass_object_index = True
scene.use_nodes = True
tree = scene.node_tree
tree.nodes.clear()
rl = tree.nodes.new('CompositorNodeRLayers')
fo = tree.nodes.new('CompositorNodeOutputFile')
fo.base_path = out_dir + '/frame_'
fo.format.file_format = 'OPEN_EXR_MULTILAYER'
fo.format.color_depth = '32'
fo.layer_slots.new('Depth')
fo.layer_slots.new('IndexOB')
tree.links.new(rl.outputs['Image'], fo.inputs['Image'])
tree.links.new(rl.outputs['Depth'], fo.inputs['Depth'])
tree.links.new(rl.outputs['IndexOB'], fo.inputs['IndexOB'])
scene.frame_set(1)
bpy.ops.render.render(write_still=False)
)PY";

TEST(ExrBlenderTest, ReadsDepthAndIndexFromBlenderMultilayerExr) {
  std::string blender = EnvOr("PAW4D_BLENDER", "");
  if (blender.empty()) GTEST_SKIP() << "Blender not installed (PAW4D_BLENDER empty)";
  TempDir dir;
  std::ofstream(dir / "multilayer.py") << kScript;
  std::string command = blender + " -b --factory-startup -noaudio --python-exit-code 2 -P " +
                        (dir / "multilayer.py").string() + " -- " + dir.path().string() + " > " +
                        (dir / "blender.log").string() + " 2>&1";
  ASSERT_EQ(RunCommand(command), 0) << "see " << (dir / "blender.log").string();
  fs::path exr = dir / "frame_0001.exr";
  ASSERT_TRUE(fs::exists(exr));

  std::vector<std::string> names = ExrChannelNames(exr);
  EXPECT_NE(std::find(names.begin(), names.end(), "Depth.V"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "IndexOB.V"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "Image.R"), names.end());

  cv::Mat depth = ReadExrChannel(exr, "Depth.V");
  cv::Mat index = ReadExrChannel(exr, "IndexOB.V");
  ASSERT_EQ(depth.size(), cv::Size(32, 24));
  ASSERT_EQ(index.size(), cv::Size(32, 24));
  // fx = 50/36·32 = 44.44 px, principal point (15.5, 11.5): the plane's edges x, y = ±1 m at
  // 5 m land at 15.5 ± 8.89 and 11.5 ± 8.89, so pixel centres u in 7..24, v in 3..20 see it.
  int covered = 0;
  for (int v = 0; v < 24; ++v)
    for (int u = 0; u < 32; ++u) {
      bool inside = u >= 7 && u <= 24 && v >= 3 && v <= 20;
      EXPECT_EQ(index.at<float>(v, u), inside ? 1.0f : 0.0f) << u << "," << v;
      if (inside) {
        EXPECT_NEAR(depth.at<float>(v, u), 5.0f, 1e-5f) << u << "," << v;  // planar z, metres
        ++covered;
      } else {
        EXPECT_GT(depth.at<float>(v, u), 1e9f) << u << "," << v;  // Blender's background depth
      }
    }
  EXPECT_EQ(covered, 18 * 18);
  EXPECT_THROW(ReadExrChannel(exr, "Normal.X"), FormatError);
}

}  // namespace
}  // namespace paw4d
