// Rasteriser against analytic cases, a brute-force ray caster and its own invariants.
#include "core/raster.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/mesh.h"
#include "tests/eval/test_meshes.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

// Camera at the world origin with OpenCV axes (world == camera coordinates).
Camera IdentityCamera(int width, int height, double focal) {
  Camera camera;
  camera.intrinsics = Intrinsics::FromFocal(focal, width, height);
  return camera;
}

// World point that projects to pixel (u, v) at planar depth z.
Vec3d At(const Camera& camera, double u, double v, double z) { return camera.Unproject(Vec2d(u, v), z); }

int CountCovered(const cv::Mat& face_id) { return cv::countNonZero(face_id >= 0); }

// Icosphere subdivided `levels` times, radius `r`, centre `c`; faces CCW seen from outside (the
// evaluator tests' mesh, as a core Mesh).
Mesh Icosphere(int levels, double r, const Vec3d& c) {
  const eval::testing::TriMesh sphere = eval::testing::Icosphere(r, c, levels);
  Mesh mesh;
  mesh.vertices = sphere.v;
  mesh.faces = sphere.f;
  return mesh;
}

// A quad (two triangles, shared diagonal 0-2) with the given world corners.
void Quad(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, MatX3d& V, MatX3i& F) {
  V.resize(4, 3);
  V.row(0) = a;
  V.row(1) = b;
  V.row(2) = c;
  V.row(3) = d;
  F.resize(2, 3);
  F << 0, 1, 2, 0, 2, 3;
}

TEST(Raster, SquareAtKnownDepthCoversExactlyTheExpectedPixels) {
  const Camera camera = IdentityCamera(64, 48, 50.0);
  MatX3d V;
  MatX3i F;
  // Corners between pixel centres: u in [10.3, 20.7] covers 11..20, v in [5.2, 40.9] covers 6..40.
  const double z = 2.0;
  Quad(At(camera, 10.3, 5.2, z), At(camera, 20.7, 5.2, z), At(camera, 20.7, 40.9, z), At(camera, 10.3, 40.9, z), V, F);
  RasterResult r = Rasterize(camera, V, F);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      const bool inside = u >= 11 && u <= 20 && v >= 6 && v <= 40;
      ASSERT_EQ(r.face_id.at<int32_t>(v, u) >= 0, inside) << u << "," << v;
      ASSERT_EQ(r.Mask().at<uint8_t>(v, u), inside ? 255 : 0);
      if (inside) EXPECT_NEAR(r.depth.at<float>(v, u), z, 1e-6);
      else EXPECT_EQ(r.depth.at<float>(v, u), 0.0f);
    }
  EXPECT_EQ(CountCovered(r.face_id), 10 * 35);
}

TEST(Raster, EdgesThroughPixelCentresFollowTheTopLeftRule) {
  const Camera camera = IdentityCamera(64, 48, 50.0);
  MatX3d V;
  MatX3i F;
  // Corners exactly on pixel centres: the left and top edges are in, right and bottom out.
  Quad(At(camera, 10, 5, 3), At(camera, 20, 5, 3), At(camera, 20, 40, 3), At(camera, 10, 40, 3), V, F);
  RasterResult r = Rasterize(camera, V, F);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      const bool inside = u >= 10 && u < 20 && v >= 5 && v < 40;
      ASSERT_EQ(r.face_id.at<int32_t>(v, u) >= 0, inside) << u << "," << v;
    }
  // The diagonal passes through pixel centres too; each of them belongs to exactly one face,
  // and the same square drawn with the other diagonal covers the same pixels.
  F << 1, 2, 3, 1, 3, 0;
  RasterResult r2 = Rasterize(camera, V, F);
  EXPECT_EQ(cv::countNonZero(r.Mask() != r2.Mask()), 0);
}

TEST(Raster, TiltedPlaneDepthMatchesTheAnalyticPlane) {
  const Camera camera = IdentityCamera(80, 60, 70.0);
  // Plane z = 3 + 0.4 x - 0.25 y in camera coordinates, covering the whole image.
  const double z0 = 3, a = 0.4, b = -0.25;
  auto on_plane = [&](double u, double v) {
    const double dx = (u - camera.intrinsics.cx) / camera.intrinsics.fx;
    const double dy = (v - camera.intrinsics.cy) / camera.intrinsics.fy;
    const double z = z0 / (1 - a * dx - b * dy);
    return Vec3d(dx * z, dy * z, z);
  };
  MatX3d V;
  MatX3i F;
  Quad(on_plane(-5, -5), on_plane(90, -5), on_plane(90, 70), on_plane(-5, 70), V, F);
  RasterResult r = Rasterize(camera, V, F);
  ASSERT_EQ(CountCovered(r.face_id), 80 * 60);
  double worst = 0;
  for (int v = 0; v < 60; ++v)
    for (int u = 0; u < 80; ++u) {
      const double expected = on_plane(u, v).z();
      worst = std::max(worst, std::abs(r.depth.at<float>(v, u) - expected) / expected);
    }
  EXPECT_LT(worst, 1e-5);
}

// Each face drawn alone; returns how many faces cover each pixel.
cv::Mat CoverageCount(const Camera& camera, const MatX3d& V, const MatX3i& F) {
  cv::Mat count(camera.intrinsics.height, camera.intrinsics.width, CV_32SC1, cv::Scalar(0));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    MatX3i one = F.row(f);
    RasterResult r = Rasterize(camera, V, one);
    count += (r.face_id >= 0) / 255;
  }
  return count;
}

TEST(Raster, TrianglesSharingAnEdgeCoverEachPixelExactlyOnce) {
  const Camera camera = IdentityCamera(48, 40, 40.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coord(-6, 54), depth(1.0, 6.0);
  std::uniform_int_distribution<int> pixel(0, 47), bit(0, 3);
  int shared_pixels = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // Shared edge p-q, with the two other corners on opposite sides. Often the edge runs
    // through pixel centres: integer endpoints, horizontal, vertical or diagonal.
    Vec2d p(coord(rng), coord(rng)), q(coord(rng), coord(rng));
    const int kind = bit(rng);
    if (kind >= 1) {
      p = Vec2d(pixel(rng), pixel(rng));
      q = p + Vec2d(pixel(rng) - 24, pixel(rng) - 24);
      if (kind == 2) q.y() = p.y();  // horizontal through centres
      if (kind == 3) q.x() = p.x();  // vertical through centres
    }
    if ((q - p).norm() < 1) continue;
    const Vec2d dir = (q - p).normalized(), normal(-dir.y(), dir.x());
    const Vec2d mid = p + (q - p) * std::uniform_real_distribution<double>(0, 1)(rng);
    const Vec2d s = mid + normal * std::uniform_real_distribution<double>(2, 30)(rng);
    const Vec2d t = mid - normal * std::uniform_real_distribution<double>(2, 30)(rng);
    // Random depths: perspective, the two faces are not coplanar.
    MatX3d V(4, 3);
    V.row(0) = At(camera, p.x(), p.y(), depth(rng));
    V.row(1) = At(camera, q.x(), q.y(), depth(rng));
    V.row(2) = At(camera, s.x(), s.y(), depth(rng));
    V.row(3) = At(camera, t.x(), t.y(), depth(rng));
    MatX3i F(2, 3);
    F << 0, 1, 2, 1, 0, 3;
    RasterResult a = Rasterize(camera, V, F.topRows(1)), b = Rasterize(camera, V, F.bottomRows(1));
    const cv::Mat both = (a.face_id >= 0) & (b.face_id >= 0);
    ASSERT_EQ(cv::countNonZero(both), 0) << "trial " << trial;
    // Pixel centres on the shared edge (well inside its ends) belong to one of the two faces.
    const double len = (q - p).norm();
    for (int v = 0; v < 40; ++v)
      for (int u = 0; u < 48; ++u) {
        const Vec2d x(u, v);
        const double along = (x - p).dot(dir), across = (x - p).dot(normal);
        if (std::abs(across) < 1e-9 && along > 1 && along < len - 1) {
          ++shared_pixels;
          ASSERT_TRUE(a.face_id.at<int32_t>(v, u) >= 0 || b.face_id.at<int32_t>(v, u) >= 0)
              << "crack at " << u << "," << v << " trial " << trial;
        }
      }
  }
  EXPECT_GT(shared_pixels, 100);  // the configurations really put pixel centres on the edges
}

TEST(Raster, JitteredGridWithFansAroundPixelCentresHasNoCracksOrOverlaps) {
  const Camera camera = IdentityCamera(40, 32, 30.0);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    // A grid over more than the image: every pixel is covered exactly once. Half the grid
    // vertices sit exactly on pixel centres, where up to 6 faces meet.
    const int nx = 7, ny = 6;
    MatX3d V(nx * ny, 3);
    std::uniform_real_distribution<double> jitter(-2.0, 2.0), depth(2, 5);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        double u = -4 + i * 8.0, v = -4 + j * 8.0;
        if (i > 0 && j > 0 && i < nx - 1 && j < ny - 1) {
          u += jitter(rng);
          v += jitter(rng);
          if ((i + j + trial) % 2 == 0) {
            u = std::round(u);
            v = std::round(v);
          }
        }
        V.row(j * nx + i) = At(camera, u, v, depth(rng));
      }
    MatX3i F(2 * (nx - 1) * (ny - 1), 3);
    int f = 0;
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
        if ((i + j) % 2) {
          F.row(f++) << a, b, c;
          F.row(f++) << a, c, d;
        } else {
          F.row(f++) << a, b, d;
          F.row(f++) << b, c, d;
        }
      }
    const cv::Mat count = CoverageCount(camera, V, F);
    double lo, hi;
    cv::minMaxLoc(count, &lo, &hi);
    EXPECT_EQ(lo, 1) << "trial " << trial;
    EXPECT_EQ(hi, 1) << "trial " << trial;
  }
}

TEST(Raster, ClosedSphereHasNoHoles) {
  const int W = 96, H = 96;
  const Camera camera = IdentityCamera(W, H, 80.0);
  const double D = 4, radius = 1;
  Mesh sphere = Icosphere(3, radius, Vec3d(0, 0, D));
  for (bool cull : {false, true}) {
    RasterOptions options;
    options.cull_backfaces = cull;
    RasterResult r = Rasterize(camera, sphere.vertices, sphere.faces, options);
    const double rpx = 80.0 * std::tan(std::asin(radius / D));
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const double d = std::hypot(u - camera.intrinsics.cx, v - camera.intrinsics.cy);
        const bool covered = r.face_id.at<int32_t>(v, u) >= 0;
        if (d < 0.97 * rpx) {
          ASSERT_TRUE(covered) << "hole at " << u << "," << v;
        }
        if (d > 1.01 * rpx) {
          ASSERT_FALSE(covered);
        }
        if (covered) {
          const float z = r.depth.at<float>(v, u);
          ASSERT_GE(z, D - radius - 1e-6);
          ASSERT_LE(z, D + 1e-6);  // the front half is visible
        }
      }
  }
}

TEST(Raster, BackfaceCullingDropsClockwiseFaces) {
  const Camera camera = IdentityCamera(32, 32, 30.0);
  // Counter-clockwise as seen from the camera: on screen (y down) it goes right, then up.
  MatX3d V(3, 3);
  V.row(0) = At(camera, 5, 25, 2);
  V.row(1) = At(camera, 25, 25, 2);
  V.row(2) = At(camera, 15, 5, 2);
  MatX3i front(1, 3), back(1, 3);
  front << 0, 1, 2;
  back << 0, 2, 1;
  RasterOptions cull;
  cull.cull_backfaces = true;
  EXPECT_GT(CountCovered(Rasterize(camera, V, front, cull).face_id), 50);
  EXPECT_EQ(CountCovered(Rasterize(camera, V, back, cull).face_id), 0);
  EXPECT_EQ(CountCovered(Rasterize(camera, V, back).face_id), CountCovered(Rasterize(camera, V, front).face_id));
  // Consistent with the mesh convention: a sphere's visible faces are its front faces.
  Mesh sphere = Icosphere(2, 1, Vec3d(0, 0, 4));
  RasterResult all = Rasterize(camera, sphere.vertices, sphere.faces), culled = Rasterize(camera, sphere.vertices, sphere.faces, cull);
  EXPECT_EQ(cv::countNonZero(all.face_id != culled.face_id), 0);
}

TEST(Raster, NearPlaneClipping) {
  const int W = 64, H = 64;
  const Camera camera = IdentityCamera(W, H, 20.0);
  // Floor y = 1 (below the camera) reaching behind it: z from -5 to 50.
  MatX3d V(3, 3);
  V << -10, 1, -5, 10, 1, -5, 0, 1, 50;
  MatX3i F(1, 3);
  F << 0, 1, 2;
  RasterOptions options;
  options.near = 1.0;
  RasterResult r = Rasterize(camera, V, F, options);
  const Intrinsics& k = camera.intrinsics;
  int checked = 0;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const double dy = (v - k.cy) / k.fy, dx = (u - k.cx) / k.fx;
      const bool covered = r.face_id.at<int32_t>(v, u) >= 0;
      if (dy <= 0) {
        ASSERT_FALSE(covered);
        continue;
      }
      const double z = 1 / dy, x = dx * z;
      // Inside the triangle (in the floor's x-z coordinates) and in front of the near plane.
      const double half_width = 10 * (50 - z) / 55;  // x extent at this z
      const double margin_z = 0.02 * z, margin_x = 0.02 * std::max(1.0, std::abs(x));
      const bool surely_in = z > 1 + margin_z && z < 50 - margin_z && std::abs(x) < half_width - margin_x;
      const bool surely_out = z < 1 - margin_z || std::abs(x) > half_width + margin_x || z > 50 + margin_z;
      if (surely_in) {
        ASSERT_TRUE(covered) << u << "," << v;
        EXPECT_NEAR(r.depth.at<float>(v, u) / z, 1.0, 1e-5);
        ++checked;
      }
      if (surely_out) {
        ASSERT_FALSE(covered) << u << "," << v;
      }
      if (covered) {
        ASSERT_GE(r.depth.at<float>(v, u), 1.0 - 1e-3);
      }
    }
  EXPECT_GT(checked, 200);
  // Entirely behind the camera: nothing; a vertex exactly at the camera centre: no crash.
  MatX3d behind = V;
  behind.col(2).array() -= 100;
  EXPECT_EQ(CountCovered(Rasterize(camera, behind, F).face_id), 0);
  MatX3d through = V;
  through.row(0) << 0, 0, 0;
  EXPECT_NO_THROW(Rasterize(camera, through, F));
  // Edge-on (its plane contains the camera centre): a line on screen, no area, no pixels.
  MatX3d edge_on(3, 3);
  edge_on << -1, 0.05, 2, 1, 0.05, 2, 0, 0.1, 4;  // on the row of pixel centres v = 32
  EXPECT_EQ(CountCovered(Rasterize(camera, edge_on, F).face_id), 0);
}

TEST(Raster, ClippedFacesSharingEdgesStillCoverEachPixelOnce) {
  const int W = 48, H = 40;
  const Camera camera = IdentityCamera(W, H, 20.0);
  // A floor y = 1 from z = -6 (behind the camera) to z = 30, x in [-2e4, 2e4] (far beyond the
  // guard band near the camera), as a jittered grid: many shared edges cross the near plane and
  // the guard band planes, so both faces of such an edge are clipped.
  const int nx = 9, nz = 8;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  MatX3d V(nx * nz, 3);
  for (int j = 0; j < nz; ++j)
    for (int i = 0; i < nx; ++i) {
      double x = i == 0 ? -2e4 : i == nx - 1 ? 2e4 : -6 + 1.5 * (i - 1) + jitter(rng);
      double z = j == 0 ? -6 : j == nz - 1 ? 30 : -2 + 1.2 * j + jitter(rng);
      V.row(j * nx + i) << x, 1, z;
    }
  MatX3i F(2 * (nx - 1) * (nz - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < nz; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      F.row(f++) << a, b, c;
      F.row(f++) << a, c, d;
    }
  for (double near : {0.05, 0.5, 1.3}) {
    cv::Mat count(H, W, CV_32SC1, cv::Scalar(0));
    for (Eigen::Index g = 0; g < F.rows(); ++g) {
      RasterOptions options;
      options.near = near;
      count += (Rasterize(camera, V, F.row(g), options).face_id >= 0) / 255;
    }
    const Intrinsics& k = camera.intrinsics;
    int interior = 0;
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        ASSERT_LE(count.at<int32_t>(v, u), 1) << u << "," << v << " near " << near;
        const double dy = (v - k.cy) / k.fy;
        if (dy <= 0) continue;
        const double z = 1 / dy;  // where the pixel's ray meets the floor
        if (z > near * 1.01 && z < 29) {
          ASSERT_EQ(count.at<int32_t>(v, u), 1) << "crack at " << u << "," << v << " near " << near;
          ++interior;
        }
      }
    EXPECT_GT(interior, 100);
  }
}

TEST(Raster, HugeTrianglesNearTheCameraAreClippedToTheGuardBand) {
  const Camera camera = IdentityCamera(40, 30, 1000.0);
  // A wall at z = 2 m whose corners project to ~5e6 px, beyond the 2^20 px guard band.
  MatX3d V(4, 3);
  V << -1e4, -1e4, 2, 1e4, -1e4, 2, 1e4, 1e4, 2, -1e4, 1e4, 2;
  MatX3i F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  RasterResult r = Rasterize(camera, V, F);
  EXPECT_EQ(CountCovered(r.face_id), 40 * 30);
  const cv::Mat count = CoverageCount(camera, V, F);
  double lo, hi;
  cv::minMaxLoc(count, &lo, &hi);
  EXPECT_EQ(lo, 1);
  EXPECT_EQ(hi, 1);
}

// Independent reference: Möller–Trumbore ray casting in double precision.
struct Hit {
  int face = -1;
  double z = 0;
  double margin = 0;  // smallest barycentric of the hit face (distance from its edges)
  double gap = 1e300; // depth difference to the next-closest hit
};
Hit CastRay(const Camera& camera, const MatX3d& V, const MatX3i& F, int u, int v) {
  const Vec3d o = camera.center_in_world();
  const Vec3d dir = camera.Unproject(Vec2d(u, v), 1.0) - o;
  Hit best;
  double second = 1e300;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Vec3d e1 = b - a, e2 = c - a, pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-15) continue;
    const Vec3d tv = o - a;
    const double b1 = tv.dot(pv) / det;
    const Vec3d qv = tv.cross(e1);
    const double b2 = dir.dot(qv) / det, t = e2.dot(qv) / det;
    if (b1 < 0 || b2 < 0 || b1 + b2 > 1 || t <= 0) continue;
    const double z = t;  // dir has unit planar depth
    if (z < best.z || best.face < 0) {
      second = best.face < 0 ? second : best.z;
      best.face = static_cast<int>(f);
      best.z = z;
      best.margin = std::min({b1, b2, 1 - b1 - b2});
    } else {
      second = std::min(second, z);
    }
  }
  best.gap = second - best.z;
  return best;
}

TEST(Raster, AgreesWithBruteForceRayCastingOnATriangleSoup) {
  Intrinsics k = Intrinsics::FromFocal(90.0, 100, 80);
  const Camera camera = LookAt(Vec3d(3, -4, 2), Vec3d(0, 0, 0.5), k);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-1, 1);
  const int nf = 60;
  MatX3d V(3 * nf, 3);
  MatX3i F(nf, 3);
  for (int f = 0; f < nf; ++f) {
    const Vec3d c(pos(rng), pos(rng), 0.5 + pos(rng));
    for (int j = 0; j < 3; ++j) V.row(3 * f + j) = c + 0.6 * Vec3d(pos(rng), pos(rng), pos(rng));
    F.row(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  }
  RasterResult r = Rasterize(camera, V, F);
  int compared = 0;
  for (int v = 0; v < 80; ++v)
    for (int u = 0; u < 100; ++u) {
      const Hit hit = CastRay(camera, V, F, u, v);
      const int id = r.face_id.at<int32_t>(v, u);
      if (hit.face < 0) {
        // Misses by far: no face covers this pixel unless it lies on an edge.
        continue;
      }
      if (hit.margin < 1e-3 || hit.gap < 1e-6) continue;  // edge or near-tie: either answer is fine
      ASSERT_EQ(id, hit.face) << u << "," << v;
      EXPECT_NEAR(r.depth.at<float>(v, u), hit.z, 1e-5 * hit.z);
      ++compared;
    }
  EXPECT_GT(compared, 500);
}

TEST(Raster, IdenticalOutputForAnyThreadCount) {
  Intrinsics k = Intrinsics::FromFocal(150.0, 160, 120);
  const Camera camera = LookAt(Vec3d(0.5, -3, 1.2), Vec3d(0, 0, 0), k);
  Mesh sphere = Icosphere(3, 0.8, Vec3d(0, 0, 0));
  // Plus duplicated faces (exact depth ties) and a second overlapping sphere.
  Mesh other = Icosphere(2, 0.6, Vec3d(0.4, -0.3, 0.2));
  MatX3d V(sphere.num_vertices() + other.num_vertices(), 3);
  V << sphere.vertices, other.vertices;
  MatX3i F(sphere.num_faces() * 2 + other.num_faces(), 3);
  F << sphere.faces, other.faces.array() + sphere.num_vertices(), sphere.faces;
  std::vector<RasterResult> results;
  for (int threads : {1, 2, 3, 0}) {
    RasterOptions options;
    options.num_threads = threads;
    results.push_back(Rasterize(camera, V, F, options));
  }
  for (size_t i = 1; i < results.size(); ++i) {
    EXPECT_EQ(cv::countNonZero(results[i].face_id != results[0].face_id), 0);
    EXPECT_EQ(cv::norm(results[i].depth, results[0].depth, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(results[i].bary, results[0].bary, cv::NORM_INF), 0);
  }
  // Ties go to the smaller face id: the duplicated copies (ids >= #F sphere + #F other) never win.
  double lo, hi;
  cv::minMaxLoc(results[0].face_id, &lo, &hi);
  EXPECT_LT(hi, sphere.num_faces() + other.num_faces());
  EXPECT_GT(CountCovered(results[0].face_id), 5000);
}

TEST(Raster, RasterizeIntoReusesBuffersWithoutStaleContent) {
  Intrinsics k = Intrinsics::FromFocal(60.0, 64, 48);
  const Camera camera = LookAt(Vec3d(0, -4, 0.5), Vec3d(0, 0, 0), k);
  Mesh big = Icosphere(2, 1.2, Vec3d(0, 0, 0)), small = Icosphere(1, 0.3, Vec3d(0.2, 0, 0.1));
  RasterResult reused;
  RasterizeInto(camera, big.vertices, big.faces, {}, reused);
  const uchar* data = reused.depth.data;
  RasterizeInto(camera, small.vertices, small.faces, {}, reused);
  EXPECT_EQ(reused.depth.data, data);  // same buffer
  const RasterResult fresh = Rasterize(camera, small.vertices, small.faces);
  EXPECT_EQ(cv::countNonZero(reused.face_id != fresh.face_id), 0);
  EXPECT_EQ(cv::norm(reused.depth, fresh.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(reused.bary, fresh.bary, cv::NORM_INF), 0);
  Camera larger = camera;
  larger.intrinsics = k.Resized(80, 60);
  RasterizeInto(larger, small.vertices, small.faces, {}, reused);
  EXPECT_EQ(reused.depth.size(), cv::Size(80, 60));
}

TEST(Raster, EqualDepthTieGoesToTheSmallerFaceIdWhateverTheOrder) {
  const Camera camera = IdentityCamera(32, 32, 30.0);
  MatX3d V(3, 3);
  V.row(0) = At(camera, 2, 2, 2);
  V.row(1) = At(camera, 30, 2, 2);
  V.row(2) = At(camera, 2, 30, 2);
  MatX3i F(3, 3);
  F << 0, 2, 1, 0, 1, 2, 1, 2, 0;  // same triangle three times, two windings
  RasterResult r = Rasterize(camera, V, F);
  cv::Mat covered = r.face_id >= 0;
  EXPECT_GT(cv::countNonZero(covered), 300);
  EXPECT_EQ(cv::countNonZero(r.face_id > 0), 0);
}

TEST(Raster, PerspectiveCorrectInterpolationOfALinearAttributeIsExact) {
  Intrinsics k = Intrinsics::FromFocal(60.0, 64, 48);
  const Camera camera = LookAt(Vec3d(2, -2.5, 1.5), Vec3d(0, 0, 0), k);
  // A strongly tilted quad (depth varies by a factor ~4 across it).
  MatX3d V(4, 3);
  V << -2, -1, 0, 2, -1, 0, 2, 6, 0, -2, 6, 0;
  MatX3i F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  RasterResult r = Rasterize(camera, V, F);
  // attribute(x) = A x + c (world coordinates), 3 channels + 1.
  Eigen::Matrix<double, 4, 3> A;
  A << 1, 2, 3, -0.5, 0.25, 1, 0, 0, 2, 3, -1, 0.5;
  const Eigen::Vector4d c(0.1, -0.2, 0.3, 1.0);
  MatXd attr(4, 4);
  for (int i = 0; i < 4; ++i) attr.row(i) = (A * Vec3d(V.row(i).transpose()) + c).transpose();
  cv::Mat image = InterpolateVertexAttribute(r, F, attr);
  ASSERT_EQ(image.type(), CV_32FC4);
  int n = 0;
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      if (r.face_id.at<int32_t>(v, u) < 0) {
        ASSERT_EQ(image.at<cv::Vec4f>(v, u), cv::Vec4f(0, 0, 0, 0));
        continue;
      }
      const Vec3d x = camera.Unproject(Vec2d(u, v), r.depth.at<float>(v, u));
      const Eigen::Vector4d expected = A * x + c;
      const cv::Vec4f got = image.at<cv::Vec4f>(v, u);
      for (int ch = 0; ch < 4; ++ch) ASSERT_NEAR(got[ch], expected[ch], 2e-5 * (1 + std::abs(expected[ch])));
      const cv::Vec3f b = r.bary.at<cv::Vec3f>(v, u);
      ASSERT_NEAR(b[0] + b[1] + b[2], 1.0, 1e-6);
      ++n;
    }
  EXPECT_GT(n, 1000);
}

TEST(Raster, BadInputsThrowValueError) {
  const Camera camera = IdentityCamera(16, 16, 10.0);
  MatX3d V(3, 3);
  V << 0, 0, 1, 1, 0, 1, 0, 1, 1;
  MatX3i F(1, 3);
  F << 0, 1, 3;
  EXPECT_THROW(Rasterize(camera, V, F), ValueError);
  F << 0, 1, -1;
  EXPECT_THROW(Rasterize(camera, V, F), ValueError);
  F << 0, 1, 2;
  MatX3d bad = V;
  bad(1, 1) = std::nan("");
  EXPECT_THROW(Rasterize(camera, bad, F), ValueError);
  bad(1, 1) = 1e300;
  EXPECT_THROW(Rasterize(camera, bad, F), ValueError);
  RasterOptions options;
  options.near = 0;
  EXPECT_THROW(Rasterize(camera, V, F, options), ValueError);
  options.near = 1e-3;
  options.num_threads = -1;
  EXPECT_THROW(Rasterize(camera, V, F, options), ValueError);
  Camera no_focal = camera;
  no_focal.intrinsics.fx = 0;
  EXPECT_THROW(Rasterize(no_focal, V, F), ValueError);
  RasterResult r = Rasterize(camera, V, F);
  EXPECT_THROW(InterpolateVertexAttribute(r, F, MatXd(3, 5)), ValueError);
  EXPECT_THROW(InterpolateVertexAttribute(r, F, MatXd(2, 3)), ValueError);
  // Empty meshes draw nothing.
  RasterResult empty = Rasterize(camera, MatX3d(0, 3), MatX3i(0, 3));
  EXPECT_EQ(CountCovered(empty.face_id), 0);
}

// RasterOptions::Check (core/option_checks.h): the defaults pass, a bad value names the field.
TEST(Raster, OptionsCheckNamesTheField) {
  EXPECT_NO_THROW(RasterOptions{}.Check());
  RasterOptions o;
  o.near = 0;
  paw4d::testing::ExpectError<ValueError>([&] { o.Check(); }, "RasterOptions.near (near plane, metres) must be finite and > 0 (got 0)");
  o.near = std::numeric_limits<double>::infinity();
  paw4d::testing::ExpectError<ValueError>([&] { o.Check(); }, "RasterOptions.near");
  o = {};
  o.num_threads = -2;
  paw4d::testing::ExpectError<ValueError>([&] { o.Check(); }, "RasterOptions.num_threads must be >= 0 (got -2) (0 = TBB's default)");
}

TEST(Raster, ShadeMeshDrawsTheMeshOverTheBackground) {
  Intrinsics k = Intrinsics::FromFocal(60.0, 64, 64);
  const Camera camera = LookAt(Vec3d(0, -4, 0), Vec3d(0, 0, 0), k);
  Mesh sphere = Icosphere(2, 1.0, Vec3d(0, 0, 0));
  cv::Mat grey = ShadeMesh(camera, sphere.vertices, sphere.faces);
  ASSERT_EQ(grey.type(), CV_8UC3);
  EXPECT_EQ(grey.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
  const cv::Vec3b centre = grey.at<cv::Vec3b>(32, 32);
  EXPECT_EQ(centre[0], centre[1]);
  EXPECT_LT(centre[0], 250);
  MatX3d red = MatX3d::Zero(sphere.num_vertices(), 3);
  red.col(0).setOnes();
  cv::Mat coloured = ShadeMesh(camera, sphere.vertices, sphere.faces, red, cv::Scalar(0, 0, 0));
  const cv::Vec3b c = coloured.at<cv::Vec3b>(32, 32);
  EXPECT_GT(c[2], 100);  // BGR: red channel last
  EXPECT_EQ(c[0], 0);
  EXPECT_EQ(coloured.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
}

}  // namespace
}  // namespace paw4d
