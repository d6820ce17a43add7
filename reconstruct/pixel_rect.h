#pragma once
// Inclusive pixel rectangles: the renderer and the loss terms restrict their image loops to where
// the animal (rendered or observed) can be, so that the cost follows its size, not the image's.
#include <algorithm>

namespace paw4d::recon {

struct PixelRect {
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;
  bool empty() const { return u1 < u0 || v1 < v0; }
  static PixelRect Full(int width, int height) { return {0, 0, width - 1, height - 1}; }
  PixelRect Union(const PixelRect& o) const {
    if (empty()) return o;
    if (o.empty()) return *this;
    return {std::min(u0, o.u0), std::min(v0, o.v0), std::max(u1, o.u1), std::max(v1, o.v1)};
  }
  // Grown by `pixels` on every side, clamped to the width × height image (empty stays empty).
  PixelRect Grown(int pixels, int width, int height) const {
    if (empty()) return *this;
    return {std::max(0, u0 - pixels), std::max(0, v0 - pixels), std::min(width - 1, u1 + pixels),
            std::min(height - 1, v1 + pixels)};
  }
};

}  // namespace paw4d::recon
