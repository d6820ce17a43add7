// Links paw4d::core from an installed toolkit and uses a camera and the version.
#include <cmath>
#include <cstdio>

#include "core/camera.h"
#include "core/version.h"

int main() {
  paw4d::Camera camera = paw4d::LookAt({0, -3, 1}, {0, 0, 1}, paw4d::Intrinsics::FromFocal(100, 64, 48));
  paw4d::Vec2d uv = camera.Project({0, 0, 1});
  std::printf("paw4d %s: (%.3f, %.3f)\n", paw4d::ToolkitVersion(), uv.x(), uv.y());
  return std::abs(uv.x() - 31.5) < 1e-9 && std::abs(uv.y() - 23.5) < 1e-9 ? 0 : 1;
}
