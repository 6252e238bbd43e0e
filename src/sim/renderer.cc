#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <mvio/core/assert.h>
#include <mvio/sim/renderer.h>

namespace mvio::sim {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr std::uint8_t kMarkerDark = 20, kMarkerBright = 235;

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

struct Rect {
  long c0, c1, r0, r1;  // texel columns [c0, c1), rows [r0, r1)
  std::uint8_t grey;
  double area() const { return static_cast<double>(c1 - c0) * static_cast<double>(r1 - r0); }
};

/// The point-symmetric Fibonacci lattice of n points in [0, 1)^2: x_k = (k + 1/2) / n,
/// y_k = ((k a + m) mod n + 1/2) / n with a the previous Fibonacci number and 2 m = a - 1
/// (mod n), so that sample n - 1 - k mirrors sample k through the pixel centre.
std::vector<Vec2> fibonacciLattice(int n) {
  int a = 0, b = 1;  // consecutive Fibonacci numbers, b -> n
  while (b < n) {
    const int next = a + b;
    a = b;
    b = next;
  }
  MVIO_ASSERT(b == n && n >= 1 && n <= 89,
              "samples_per_pixel must be one of 1, 5, 8, 13, 21, 34, 55, 89 (got {})", n);
  if (n == 1) return {Vec2(0.5, 0.5)};
  int m = 0;
  while ((2 * m - (a - 1)) % n != 0) ++m;  // exists: n odd, or a - 1 even for n = 8, 34
  std::vector<Vec2> pts;
  for (int k = 0; k < n; ++k) {
    pts.emplace_back((k + 0.5) / n, ((k * a + m) % n + 0.5) / n);
  }
  return pts;
}

void gaussianBlur(std::vector<float>* img, int w, int h, double sigma) {
  const int r = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<float> k(static_cast<std::size_t>(2 * r + 1));
  double sum = 0.0;
  for (int i = -r; i <= r; ++i) {
    const double v = std::exp(-0.5 * i * i / (sigma * sigma));
    k[static_cast<std::size_t>(i + r)] = static_cast<float>(v);
    sum += v;
  }
  for (float& v : k) v = static_cast<float>(v / sum);
  std::vector<float> tmp(img->size());
  const auto at = [w](int x, int y) {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float acc = 0.0f;
      for (int i = -r; i <= r; ++i) {
        acc += k[static_cast<std::size_t>(i + r)] * (*img)[at(std::clamp(x + i, 0, w - 1), y)];
      }
      tmp[at(x, y)] = acc;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float acc = 0.0f;
      for (int i = -r; i <= r; ++i) {
        acc += k[static_cast<std::size_t>(i + r)] * tmp[at(x, std::clamp(y + i, 0, h - 1))];
      }
      (*img)[at(x, y)] = acc;
    }
  }
}

}  // namespace

const char* toString(Surface s) {
  switch (s) {
    case Surface::kWall:
      return "wall";
    case Surface::kFloor:
      return "floor";
    case Surface::kCeiling:
      return "ceiling";
  }
  return "unknown";
}

SceneParams sceneParamsFor(const VioScenarioParams& p) {
  SceneParams s;
  s.room_radius = p.room_radius;
  s.room_height = 4.0;
  s.seed = p.landmark_seed;
  return s;
}

SceneParams boxRoomAround(const std::vector<Vec3>& path, std::uint64_t seed) {
  MVIO_ASSERT(!path.empty(), "boxRoomAround: an empty path");
  Vec3 lo = path.front(), hi = path.front();
  for (const Vec3& p : path) {
    MVIO_ASSERT(p.allFinite(), "boxRoomAround: a non-finite point");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  SceneParams s;
  s.shape = RoomShape::kBox;
  s.seed = seed;
  const double margin = std::max(1.5, 0.25 * std::max(hi.x() - lo.x(), hi.y() - lo.y()));
  const double cell = s.texel;
  const auto down = [cell](double v) { return cell * std::floor(v / cell); };
  const auto up = [cell](double v) { return cell * std::ceil(v / cell); };
  s.box_min = Vec2(down(lo.x() - margin), down(lo.y() - margin));
  s.box_max = Vec2(up(hi.x() + margin), up(hi.y() + margin));
  s.floor_z = down(lo.z() - 1.0);
  s.room_height = up(hi.z() + std::max(2.0, margin)) - s.floor_z;
  return s;
}

// ---------------------------------------------------------------------------------------
// Scene

void Scene::Texture::fill(long c0, long c1, long r0, long r1, std::uint8_t value) {
  r0 = std::max(r0, 0L);
  r1 = std::min(r1, static_cast<long>(rows));
  if (!wrap_u) {
    c0 = std::max(c0, 0L);
    c1 = std::min(c1, static_cast<long>(cols));
  }
  for (long r = r0; r < r1; ++r) {
    for (long c = c0; c < c1; ++c) {
      long cc = c % cols;
      if (cc < 0) cc += cols;
      texels[index(cc, r)] = value;
    }
  }
}

Scene::Scene(const SceneParams& params) : p_(params) {
  const bool box = p_.shape == RoomShape::kBox;
  const double H = p_.room_height;
  const Vec2 lo = box ? p_.box_min : Vec2(-p_.room_radius, -p_.room_radius);
  const Vec2 hi = box ? p_.box_max : Vec2(p_.room_radius, p_.room_radius);
  const double smallest = std::min({0.5 * (hi.x() - lo.x()), 0.5 * (hi.y() - lo.y()), H});
  MVIO_ASSERT(lo.allFinite() && hi.allFinite() && std::isfinite(p_.floor_z) && H > 0 &&
                  smallest > 0 && p_.texel > 0 && p_.texel < 0.1 * smallest,
              "scene: extent [{}, {}] x [{}, {}] x [{}, {} + {}], texel {}", lo.x(), hi.x(),
              lo.y(), hi.y(), p_.floor_z, p_.floor_z, H, p_.texel);
  MVIO_ASSERT(p_.min_size >= p_.texel && p_.max_size >= p_.min_size && p_.coverage >= 0,
              "scene: rectangle sizes [{}, {}], coverage {}", p_.min_size, p_.max_size,
              p_.coverage);
  ceiling_z_ = p_.floor_z + H;
  wall_length_ = box ? 2.0 * ((hi.x() - lo.x()) + (hi.y() - lo.y())) : kTwoPi * p_.room_radius;
  Texture& wall = texture(Surface::kWall);
  wall.cols = static_cast<int>(std::lround(wall_length_ / p_.texel));
  wall.rows = static_cast<int>(std::lround(H / p_.texel));
  wall.du = wall_length_ / wall.cols;
  wall.dv = H / wall.rows;
  wall.v0 = p_.floor_z;
  wall.wrap_u = true;
  for (Surface s : {Surface::kFloor, Surface::kCeiling}) {
    Texture& t = texture(s);
    t.cols = static_cast<int>(std::ceil((hi.x() - lo.x()) / p_.texel - 1e-9));
    t.rows = static_cast<int>(std::ceil((hi.y() - lo.y()) / p_.texel - 1e-9));
    t.u0 = lo.x();
    t.v0 = lo.y();
    t.du = t.dv = p_.texel;
  }
  for (Texture& t : tex_) {
    t.inv_du = 1.0 / t.du;
    t.inv_dv = 1.0 / t.dv;
    min_feature_ = std::min({min_feature_, t.du, t.dv});
  }

  for (int si = 0; si < 3; ++si) {
    Texture& t = tex_[si];
    t.texels.assign(static_cast<std::size_t>(t.cols) * static_cast<std::size_t>(t.rows),
                    p_.background);
    std::mt19937_64 rng(splitmix64(p_.seed * 3 + static_cast<std::uint64_t>(si)));
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double extent_u = t.cols * t.du, extent_v = t.rows * t.dv;
    const double budget = p_.coverage * extent_u * extent_v;
    const double lmin = std::log(p_.min_size), lmax = std::log(p_.max_size);
    std::vector<Rect> rects;
    double area = 0.0;
    while (area < budget) {
      const double w = std::exp(lmin + (lmax - lmin) * u01(rng));
      const double aspect = std::exp(std::log(3.0) * (2.0 * u01(rng) - 1.0));
      const double h = std::clamp(w * aspect, p_.min_size, p_.max_size);
      const double cu = t.u0 + extent_u * u01(rng);
      const double cv = t.v0 - 0.5 * h + (extent_v + h) * u01(rng);
      double grey = 0.0;
      do {
        grey = 20.0 + 215.0 * u01(rng);
      } while (std::abs(grey - p_.background) < 30.0);
      Rect r{std::lround((cu - 0.5 * w - t.u0) / t.du), std::lround((cu + 0.5 * w - t.u0) / t.du),
             std::lround((cv - 0.5 * h - t.v0) / t.dv), std::lround((cv + 0.5 * h - t.v0) / t.dv),
             static_cast<std::uint8_t>(std::lround(grey))};
      r.c1 = std::max(r.c1, r.c0 + 1);
      r.r1 = std::max(r.r1, r.r0 + 1);
      rects.push_back(r);
      area += w * h;
    }
    std::stable_sort(rects.begin(), rects.end(),
                     [](const Rect& a, const Rect& b) { return a.area() > b.area(); });
    for (const Rect& r : rects) t.fill(r.c0, r.c1, r.r0, r.r1, r.grey);
  }
}

bool Scene::contains(const Vec3& p) const {
  const bool inside_walls =
      p_.shape == RoomShape::kBox
          ? p.x() > p_.box_min.x() && p.x() < p_.box_max.x() && p.y() > p_.box_min.y() &&
                p.y() < p_.box_max.y()
          : p.head<2>().squaredNorm() < p_.room_radius * p_.room_radius;
  return inside_walls && p.z() > p_.floor_z && p.z() < ceiling_z_;
}

inline Surface Scene::hitFromInside(const Vec3& o, const Vec3& d, double* t) const {
  double t_wall = std::numeric_limits<double>::infinity();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (p_.shape == RoomShape::kBox) {
    if (d.x() != 0.0) t_wall = ((d.x() > 0.0 ? p_.box_max.x() : p_.box_min.x()) - o.x()) / d.x();
    if (d.y() != 0.0) {
      t_wall = std::min(t_wall, ((d.y() > 0.0 ? p_.box_max.y() : p_.box_min.y()) - o.y()) / d.y());
    }
  } else if (a > 0.0) {  // |o_xy + t d_xy|^2 = R^2: the positive root (c < 0 inside)
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - p_.room_radius * p_.room_radius;
    const double sq = std::sqrt(b * b - a * c);
    t_wall = b <= 0.0 ? (sq - b) / a : -c / (b + sq);  // no cancellation either way
  }
  if (d.z() < 0.0) {
    const double t_floor = (p_.floor_z - o.z()) / d.z();
    if (t_floor <= t_wall) {
      *t = t_floor;
      return Surface::kFloor;
    }
  } else if (d.z() > 0.0) {
    const double t_ceiling = (ceiling_z_ - o.z()) / d.z();
    if (t_ceiling <= t_wall) {
      *t = t_ceiling;
      return Surface::kCeiling;
    }
  }
  *t = t_wall;
  return Surface::kWall;
}

inline Vec2 Scene::surfaceCoordinates(Surface s, const Vec3& p) const {
  if (s != Surface::kWall) return p.head<2>();
  if (p_.shape == RoomShape::kBox) {
    // The side the point lies on (the nearest wall plane), then the distance along the
    // perimeter: y = y_min, x = x_max, y = y_max, x = x_min, counter-clockwise.
    const Vec2 &lo = p_.box_min, &hi = p_.box_max;
    const double lx = hi.x() - lo.x(), ly = hi.y() - lo.y();
    const double d[4] = {std::abs(p.y() - lo.y()), std::abs(p.x() - hi.x()),
                         std::abs(p.y() - hi.y()), std::abs(p.x() - lo.x())};
    const int side = static_cast<int>(std::min_element(d, d + 4) - d);
    double u = 0.0;
    switch (side) {
      case 0:
        u = p.x() - lo.x();
        break;
      case 1:
        u = lx + (p.y() - lo.y());
        break;
      case 2:
        u = lx + ly + (hi.x() - p.x());
        break;
      default:
        u = 2.0 * lx + ly + (hi.y() - p.y());
        break;
    }
    if (u < 0.0) u += wall_length_;
    if (u >= wall_length_) u -= wall_length_;
    return Vec2(u, p.z());
  }
  double angle = std::atan2(p.y(), p.x());
  if (angle < 0.0) angle += kTwoPi;
  return Vec2(p_.room_radius * angle, p.z());
}

std::optional<SurfaceHit> Scene::intersect(const Vec3& origin, const Vec3& direction) const {
  if (!origin.allFinite() || !direction.allFinite() || direction.squaredNorm() == 0.0 ||
      !contains(origin)) {
    return std::nullopt;
  }
  SurfaceHit h;
  h.surface = hitFromInside(origin, direction, &h.t);
  h.point = origin + h.t * direction;
  h.st = surfaceCoordinates(h.surface, h.point);
  return h;
}

Vec3 Scene::pointAt(Surface s, const Vec2& st) const {
  switch (s) {
    case Surface::kWall: {
      if (p_.shape == RoomShape::kBox) {
        const Vec2 &lo = p_.box_min, &hi = p_.box_max;
        const double lx = hi.x() - lo.x(), ly = hi.y() - lo.y();
        double u = std::fmod(st.x(), wall_length_);
        if (u < 0.0) u += wall_length_;
        if (u < lx) return Vec3(lo.x() + u, lo.y(), st.y());
        if (u < lx + ly) return Vec3(hi.x(), lo.y() + (u - lx), st.y());
        if (u < 2.0 * lx + ly) return Vec3(hi.x() - (u - lx - ly), hi.y(), st.y());
        return Vec3(lo.x(), hi.y() - (u - 2.0 * lx - ly), st.y());
      }
      const double angle = st.x() / p_.room_radius;
      return Vec3(p_.room_radius * std::cos(angle), p_.room_radius * std::sin(angle), st.y());
    }
    case Surface::kFloor:
      return Vec3(st.x(), st.y(), p_.floor_z);
    case Surface::kCeiling:
      return Vec3(st.x(), st.y(), ceiling_z_);
  }
  return Vec3::Zero();
}

std::uint8_t Scene::albedo(Surface s, const Vec2& st) const {
  if (s != Surface::kWall) return texture(s).at(st.x(), st.y());
  double u = std::fmod(st.x(), wall_length_);
  if (u < 0.0) u += wall_length_;
  return texture(s).at(u, st.y());
}

Vec3 Scene::addMarker(Surface s, const Vec2& st, double half_size) {
  Texture& t = texture(s);
  const long c = std::lround((st.x() - t.u0) / t.du), r = std::lround((st.y() - t.v0) / t.dv);
  const long nc = std::max(1L, std::lround(half_size / t.du));
  const long nr = std::max(1L, std::lround(half_size / t.dv));
  MVIO_ASSERT(r - nr >= 0 && r + nr <= t.rows && (t.wrap_u || (c - nc >= 0 && c + nc <= t.cols)),
              "marker at ({}, {}) with half size {} leaves the {}", st.x(), st.y(), half_size,
              toString(s));
  t.fill(c - nc, c, r - nr, r, kMarkerDark);
  t.fill(c, c + nc, r, r + nr, kMarkerDark);
  t.fill(c, c + nc, r - nr, r, kMarkerBright);
  t.fill(c - nc, c, r, r + nr, kMarkerBright);
  return pointAt(s,
                 Vec2(t.u0 + static_cast<double>(c) * t.du, t.v0 + static_cast<double>(r) * t.dv));
}

// ---------------------------------------------------------------------------------------
// Renderer

std::uint64_t frameNoiseSeed(std::uint64_t seed, std::int64_t frame_index) {
  return splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(frame_index));
}

Renderer::Renderer(const CameraModel& camera, const RenderOptions& options)
    : width_(camera.width()), height_(camera.height()), options_(options) {
  MVIO_ASSERT(options.noise_sigma >= 0 && options.blur_sigma >= 0 && options.vignetting >= 0 &&
                  options.vignetting <= 1,
              "render options: noise {}, blur {}, vignetting {}", options.noise_sigma,
              options.blur_sigma, options.vignetting);
  lattice_ = fibonacciLattice(options.samples_per_pixel);
  dense_lattice_ = fibonacciLattice(options.samples_per_pixel == 1 ? 1 : 89);
  const std::size_t W = static_cast<std::size_t>(width_) + 1,
                    H = static_cast<std::size_t>(height_) + 1;
  corners_.resize(W * H);
  valid_.resize(W * H);
  for (std::size_t j = 0; j < H; ++j) {
    for (std::size_t i = 0; i < W; ++i) {
      Vec3 b;
      const Vec2 uv(static_cast<double>(i) - 0.5, static_cast<double>(j) - 0.5);
      const bool ok = camera.unproject(uv, &b) == ProjectionStatus::kOk && b.z() > 1e-9;
      valid_[j * W + i] = ok ? 1 : 0;
      corners_[j * W + i] = ok ? Vec2(b.x() / b.z(), b.y() / b.z()) : Vec2::Zero();
    }
  }
  if (options.vignetting > 0.0) {
    vignette_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        Vec3 b;
        double gain = 1.0;
        if (camera.unproject(Vec2(static_cast<double>(x), static_cast<double>(y)), &b) ==
            ProjectionStatus::kOk) {
          const double c2 = b.z() * b.z() / b.squaredNorm();
          gain = 1.0 - options.vignetting + options.vignetting * c2 * c2;
        }
        vignette_[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
                  static_cast<std::size_t>(x)] = static_cast<float>(gain);
      }
    }
  }
}

std::vector<float> Renderer::renderIntensities(const Scene& scene, const Pose3& T_w_c,
                                               RenderStats* stats) const {
  const Vec3 o = T_w_c.translation();
  MVIO_ASSERT(scene.contains(o), "the camera ({}, {}, {}) is not inside the room", o.x(), o.y(),
              o.z());
  const Mat3 R = T_w_c.rotation().matrix();
  const auto trace = [&](const Vec2& xy) {
    const Vec3 d = R.col(0) * xy.x() + R.col(1) * xy.y() + R.col(2);
    double t = 0.0;
    const Surface s = scene.hitFromInside(o, d, &t);
    const Vec3 p = o + t * d;
    const Scene::Texture& tex = scene.texture(s);
    if (s == Surface::kWall) return tex.at(scene.surfaceCoordinates(s, p).x(), p.z());
    return tex.at(p.x(), p.y());
  };

  // One ray per pixel corner: its grey level, surface and hit point.
  struct CornerHit {
    float x = 0, y = 0, z = 0;
    std::uint8_t grey = 0;
    std::uint8_t surface = 255;  // 255: the camera cannot see through this corner
  };
  const std::size_t W = static_cast<std::size_t>(width_) + 1,
                    H = static_cast<std::size_t>(height_) + 1;
  std::vector<CornerHit> hits(W * H);
  for (std::size_t k = 0; k < W * H; ++k) {
    if (!valid_[k]) continue;
    const Vec2& xy = corners_[k];
    const Vec3 d = R.col(0) * xy.x() + R.col(1) * xy.y() + R.col(2);
    double t = 0.0;
    const Surface s = scene.hitFromInside(o, d, &t);
    const Vec3 p = o + t * d;
    const Scene::Texture& tex = scene.texture(s);
    hits[k] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
               s == Surface::kWall ? tex.at(scene.surfaceCoordinates(s, p).x(), p.z())
                                   : tex.at(p.x(), p.y()),
               static_cast<std::uint8_t>(s)};
  }
  // A pixel is uniform if its four corners see the same grey level on the same surface and
  // its footprint there is smaller than every texture feature: then no edge can cross it
  // without separating its corners (up to the corner of a rectangle just poking in).
  const float max_footprint2 = static_cast<float>(scene.minFeatureSize() * scene.minFeatureSize());
  const auto dist2 = [](const CornerHit& a, const CornerHit& b) {
    const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    return dx * dx + dy * dy + dz * dz;
  };

  std::vector<float> img(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
  std::size_t supersampled = 0;
  for (std::size_t j = 0; j + 1 < H; ++j) {
    for (std::size_t i = 0; i + 1 < W; ++i) {
      const std::size_t k00 = j * W + i, k10 = k00 + 1, k01 = k00 + W, k11 = k01 + 1;
      const CornerHit &h00 = hits[k00], &h10 = hits[k10], &h01 = hits[k01], &h11 = hits[k11];
      float& out = img[j * (W - 1) + i];
      if (!(valid_[k00] && valid_[k10] && valid_[k01] && valid_[k11])) {
        out = 0.0f;
        continue;
      }
      const std::uint8_t g = h00.grey;
      const float footprint2 = std::max(dist2(h00, h11), dist2(h10, h01));
      if (h10.grey == g && h01.grey == g && h11.grey == g && h10.surface == h00.surface &&
          h01.surface == h00.surface && h11.surface == h00.surface && footprint2 < max_footprint2) {
        out = g;
        continue;
      }
      ++supersampled;
      const bool dense = footprint2 > 16.0f * max_footprint2;  // many cells: 89 samples
      const std::vector<Vec2>& lattice = dense ? dense_lattice_ : lattice_;
      const Vec2 &c00 = corners_[k00], &c10 = corners_[k10], &c01 = corners_[k01],
                 &c11 = corners_[k11];
      unsigned sum = 0;
      for (const Vec2& f : lattice) {
        const Vec2 top = c00 + f.x() * (c10 - c00), bottom = c01 + f.x() * (c11 - c01);
        sum += trace(top + f.y() * (bottom - top));
      }
      out = static_cast<float>(sum) / static_cast<float>(lattice.size());
    }
  }
  if (stats) stats->supersampled_pixels = supersampled;
  if (options_.blur_sigma > 0.0) gaussianBlur(&img, width_, height_, options_.blur_sigma);
  if (!vignette_.empty()) {
    for (std::size_t k = 0; k < img.size(); ++k) img[k] *= vignette_[k];
  }
  return img;
}

GrayImage Renderer::render(const Scene& scene, const Pose3& T_w_c) const {
  return render(scene, T_w_c, options_.noise_seed);
}

GrayImage Renderer::render(const Scene& scene, const Pose3& T_w_c, std::uint64_t noise_seed) const {
  return toImage(renderIntensities(scene, T_w_c), noise_seed);
}

GrayImage Renderer::toImage(const std::vector<float>& img, std::uint64_t noise_seed) const {
  MVIO_ASSERT(img.size() == static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_),
              "{} grey levels for a {}x{} image", img.size(), width_, height_);
  GrayImage out(width_, height_);
  std::mt19937_64 rng(noise_seed);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(options_.noise_sigma));
  const bool noisy = options_.noise_sigma > 0.0;
  for (std::size_t k = 0; k < img.size(); ++k) {
    const float v = std::clamp(img[k] + (noisy ? noise(rng) : 0.0f), 0.0f, 255.0f);
    out.pixels[k] = static_cast<std::uint8_t>(v + 0.5f);
  }
  return out;
}

GrayImage renderFrame(const Scene& scene, const CameraModel& camera, const Pose3& T_w_c,
                      const RenderOptions& options) {
  return Renderer(camera, options).render(scene, T_w_c);
}

PinholeRadtan scenarioCamera(const VioScenarioParams& p) {
  return PinholeRadtan(p.width, p.height, {p.focal, p.focal, p.cx, p.cy});
}

Pose3 cameraPose(const VioScenario& s, Timestamp t_ns) { return s.truth(t_ns).pose() * s.T_b_c; }

}  // namespace mvio::sim
