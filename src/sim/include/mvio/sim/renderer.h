#pragma once
/// Grayscale camera images of a textured room (the simulated scenario's round room, or a
/// box room around a recorded trajectory) rendered along a trajectory with a camera model. The geometry is known exactly (Scene::intersect), so a tracked pixel can be
/// back-projected to its 3D point and reprojected into another frame. Conventions
/// (surface coordinates, pixel centres, sampling, noise): docs/conventions.md, "Rendered
/// images".
#include <cstdint>
#include <optional>
#include <vector>

#include <mvio/core/image.h>
#include <mvio/geometry/pose3.h>
#include <mvio/sim/vio_scenario.h>
#include <mvio/vision/camera.h>

namespace mvio::sim {

enum class Surface : std::uint8_t { kWall, kFloor, kCeiling };
const char* toString(Surface s);

/// The room's walls: a cylinder about the z axis, or four planes (a box).
enum class RoomShape : std::uint8_t { kRound, kBox };

struct SceneParams {
  RoomShape shape = RoomShape::kRound;
  double room_radius = 10.0;  ///< kRound: the cylindrical wall x^2 + y^2 = R^2 [m]
  /// kBox: the walls x = box_min.x(), box_max.x() and y = box_min.y(), box_max.y() [m]
  Vec2 box_min = Vec2(-10.0, -10.0), box_max = Vec2(10.0, 10.0);
  double floor_z = 0.0;      ///< the floor's height [m]
  double room_height = 4.0;  ///< ceiling z = floor_z + room_height [m]
  /// Texture cell [m]: the texture is constant on each cell, every edge lies on the cell
  /// grid, and no visible feature is narrower than a cell (1.5 px at 15 m).
  double texel = 0.05;
  /// Random rectangles in surface coordinates, painted largest first over a mid-grey
  /// background: sides log-uniform in [min_size, max_size] with aspect ratios up to 3,
  /// grey levels in [20, 235] at least 30 away from the background.
  double min_size = 0.1, max_size = 1.2;  ///< [m]
  double coverage = 1.6;                  ///< total rectangle area / surface area
  std::uint8_t background = 128;
  std::uint64_t seed = 1;
};

/// The scene of a scenario: its room radius, 4 m high (the landmarks' height range), seeded
/// by its landmark seed.
SceneParams sceneParamsFor(const VioScenarioParams& p);

/// A box room around a path (e.g. a recording's camera positions), the texture seeded by
/// `seed`: the path's extent plus a horizontal margin of a quarter of its larger side (at
/// least 1.5 m) on every side, the floor 1 m below its lowest point and the ceiling that
/// margin above its highest (at least 2 m), each snapped outwards to the texture cell. A
/// machine-hall flight of 13 x 10 m gets a room of about 20 x 16 m, a Vicon-room flight of
/// 4 x 6 m one of about 7 x 9 m.
SceneParams boxRoomAround(const std::vector<Vec3>& path, std::uint64_t seed);

struct SurfaceHit {
  Vec3 point = Vec3::Zero();  ///< world coordinates
  Surface surface = Surface::kWall;
  /// Surface coordinates: wall (s, z) with s the distance along the wall: the arc length
  /// R atan2(y, x) in [0, 2 pi R) of a round room, for a box room the perimeter coordinate
  /// counter-clockwise from the corner (x_min, y_min); floor and ceiling (x, y).
  Vec2 st = Vec2::Zero();
  double t = 0.0;  ///< point = origin + t direction
};

/// The closed room, with a procedural texture on each surface (deterministic from the seed).
class Scene {
 public:
  explicit Scene(const SceneParams& params = SceneParams());

  const SceneParams& params() const { return p_; }
  /// Strictly inside the room (where a camera can be).
  bool contains(const Vec3& p) const;
  /// The first surface point on the ray origin + t direction, t > 0. The room is closed, so
  /// every ray from inside hits; nullopt if the origin is not inside or the direction is
  /// zero or not finite.
  std::optional<SurfaceHit> intersect(const Vec3& origin, const Vec3& direction) const;
  /// The world point at surface coordinates (see SurfaceHit::st).
  Vec3 pointAt(Surface s, const Vec2& st) const;
  /// The texture's grey level at surface coordinates: constant on each texel, so exact
  /// (not interpolated); coordinates outside the surface clamp to its border.
  std::uint8_t albedo(Surface s, const Vec2& st) const;

  /// Paints a checkerboard X-corner (2x2 squares of half_size, dark top-left and
  /// bottom-right in texture order, 20 and 235) centred at the texel corner nearest st, and
  /// returns the exact world point of its centre: a distinctive point at a known 3D
  /// position for tests.
  Vec3 addMarker(Surface s, const Vec2& st, double half_size);

  /// The narrowest feature the texture can show: its smallest cell [m].
  double minFeatureSize() const { return min_feature_; }
  /// The wall's length along s: 2 pi R, or the box's perimeter [m].
  double wallLength() const { return wall_length_; }

 private:
  friend class Renderer;
  struct Texture {
    int cols = 0, rows = 0;
    double u0 = 0, v0 = 0;             ///< surface coordinates of the corner of texel (0, 0)
    double du = 1, dv = 1;             ///< texel size
    double inv_du = 1, inv_dv = 1;     ///< 1 / du, 1 / dv
    bool wrap_u = false;               ///< the wall's arc length wraps around
    std::vector<std::uint8_t> texels;  ///< row-major
    std::size_t index(long c, long r) const { return static_cast<std::size_t>(r * cols + c); }
    std::uint8_t at(double u, double v) const {
      const double fu = (u - u0) * inv_du, fv = (v - v0) * inv_dv;
      long c = static_cast<long>(fu), r = static_cast<long>(fv);
      c -= fu < static_cast<double>(c) ? 1 : 0;  // floor
      r -= fv < static_cast<double>(r) ? 1 : 0;
      if (wrap_u) {
        c += c < 0 ? cols : 0;
        c -= c >= cols ? cols : 0;
      }
      c = c < 0 ? 0 : (c >= cols ? cols - 1 : c);
      r = r < 0 ? 0 : (r >= rows ? rows - 1 : r);
      return texels[index(c, r)];
    }
    void fill(long c0, long c1, long r0, long r1, std::uint8_t value);
  };
  const Texture& texture(Surface s) const { return tex_[static_cast<int>(s)]; }
  Texture& texture(Surface s) { return tex_[static_cast<int>(s)]; }
  /// The ray's first hit from inside the room (origin inside, direction non-zero).
  Surface hitFromInside(const Vec3& o, const Vec3& d, double* t) const;
  Vec2 surfaceCoordinates(Surface s, const Vec3& p) const;

  SceneParams p_;
  Texture tex_[3];
  double min_feature_ = 1e9;
  double wall_length_ = 0.0;
  double ceiling_z_ = 0.0;
};

struct RenderOptions {
  /// Samples of a pixel that is not uniform: a point-symmetric Fibonacci lattice (distinct
  /// x and y offsets, so axis-aligned edges are resolved to 1/N px); one of 1, 5, 8, 13, 21,
  /// 34, 55, 89. A pixel whose four corners see the same grey level on the same surface,
  /// less than a texture cell apart, takes that level; one whose corners are more than
  /// four cells apart (the far floor seen at grazing angles) gets 89 samples.
  int samples_per_pixel = 21;
  double noise_sigma = 2.0;      ///< additive Gaussian noise [grey levels]
  std::uint64_t noise_seed = 1;  ///< the frame's noise (see frameNoiseSeed)
  double blur_sigma = 0.0;       ///< Gaussian point-spread function after sampling [px]
  double vignetting = 0.0;       ///< 0: none; 1: the full cos^4 falloff of the bearing angle
};

struct RenderStats {
  std::size_t supersampled_pixels = 0;  ///< pixels that were not uniform
};

/// A different, reproducible noise seed for each frame of a sequence.
std::uint64_t frameNoiseSeed(std::uint64_t seed, std::int64_t frame_index);

/// Renders one camera: precomputes the bearing of every pixel corner once (through
/// CameraModel::unproject), then each frame costs one ray per pixel corner, plus
/// samples_per_pixel rays for the pixels that contain a texture edge (their bearings
/// interpolated between the corners: exact for an undistorted pinhole, within 1e-3 px for
/// EuRoC's distortion). Pixel (i, j) covers [i - 0.5, i + 0.5] x [j - 0.5, j + 0.5] in the
/// coordinates of CameraModel::project: a 3D point's texture lands exactly at project(p_c).
/// Corners the camera cannot unproject (or bearings at 90 degrees and more) render black.
class Renderer {
 public:
  explicit Renderer(const CameraModel& camera, const RenderOptions& options = RenderOptions());

  /// The image seen from T_w_c (camera pose in the world) with options().noise_seed.
  GrayImage render(const Scene& scene, const Pose3& T_w_c) const;
  GrayImage render(const Scene& scene, const Pose3& T_w_c, std::uint64_t noise_seed) const;
  /// Noise-free, unquantised grey levels (row-major), after blur and vignetting.
  std::vector<float> renderIntensities(const Scene& scene, const Pose3& T_w_c,
                                       RenderStats* stats = nullptr) const;
  /// The 8-bit image of grey levels from renderIntensities (e.g. averaged over an exposure):
  /// Gaussian noise of options().noise_sigma drawn from `noise_seed`, rounded and clamped.
  GrayImage toImage(const std::vector<float>& intensities, std::uint64_t noise_seed) const;

  const RenderOptions& options() const { return options_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_;
  RenderOptions options_;
  std::vector<Vec2> corners_;        ///< normalised (x/z, y/z) at pixel corners, (w+1)(h+1)
  std::vector<std::uint8_t> valid_;  ///< the camera could unproject that corner
  std::vector<Vec2> lattice_;        ///< sample offsets in [0, 1)^2 from the pixel's corner
  std::vector<Vec2> dense_lattice_;  ///< for pixels whose footprint spans many texture cells
  std::vector<float> vignette_;      ///< per-pixel gain; empty without vignetting
};

/// One frame, without keeping the precomputed bearings (a Renderer is faster for sequences).
GrayImage renderFrame(const Scene& scene, const CameraModel& camera, const Pose3& T_w_c,
                      const RenderOptions& options = RenderOptions());

/// The scenario's camera (pinhole, no distortion), as written to cam0/sensor.yaml.
PinholeRadtan scenarioCamera(const VioScenarioParams& p);
/// The true camera pose T_w_c = T_w_b T_b_c at a time.
Pose3 cameraPose(const VioScenario& s, Timestamp t_ns);

}  // namespace mvio::sim
