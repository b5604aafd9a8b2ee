// The tiny scene of the landmark tests and benchmark (not part of the core), in the robot frame:
// green carpet on black, beacons as banded cylinders, goals as three 20 mm walls, upright boxes for
// robots in front, ray cast into a 208 x 160 class map.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "cmdash/camera.h"
#include "raycast.h"

namespace cmdash_testing {

constexpr int kLandmarkW = 208, kLandmarkH = 160;
namespace landmark_classes {
constexpr std::uint8_t GREEN = 1, WHITE = 2, YELLOW = 4, SKY = 5, PINK = 6, RED = 7, BLACK = 9;
}

struct Beacon {
  double x, y;
  std::uint8_t top, bottom;  // band classes, top first
};
struct Goal {  // front faces at x = front, opening towards -x, centred on y = cy
  double front, cy;
  std::uint8_t cls;
};
struct Occluder {  // an upright box (a robot), white with a red middle
  double x, y, lx, ly, h;
};

struct Scene {
  std::vector<Beacon> beacons;
  std::vector<Goal> goals;
  std::vector<Occluder> boxes;
  double goal_line = 0;  // mm: a white goal line this wide in front of each goal's posts (0: none)
};

// The ray o + t d against the vertical cylinder of radius r about (cx, cy), 0 <= z <= h: t and z of the entry.
inline bool ray_cylinder(const double o[3], const double d[3], double cx, double cy, double r, double h, double* t, double* z) {
  const double ox = o[0] - cx, oy = o[1] - cy;
  const double a = d[0] * d[0] + d[1] * d[1], b = 2 * (ox * d[0] + oy * d[1]), c = ox * ox + oy * oy - r * r;
  const double disc = b * b - 4 * a * c;
  if (a < 1e-12 || disc < 0) return false;
  *t = (-b - std::sqrt(disc)) / (2 * a);
  *z = o[2] + *t * d[2];
  return *t > 0 && *z >= 0 && *z <= h;
}

inline std::uint8_t cast_landmarks(const cmdash::Camera& cam, const Scene& s, double u, double v) {
  double o[3], d[3];
  cmdash_testing::pixel_ray(cam, u, v, o, d);
  double best = 1e30;
  using namespace landmark_classes;
  std::uint8_t cls = BLACK;
  if (d[2] < 0) {
    const double t = -o[2] / d[2];
    best = t;
    cls = GREEN;
    // The goal line: its outer edge on the posts' front faces, across the goal's width and beyond.
    const double x = o[0] + t * d[0], y = o[1] + t * d[1];
    for (const Goal& g : s.goals)
      if (s.goal_line > 0 && x >= g.front - s.goal_line && x <= g.front && std::fabs(y - g.cy) <= 1500) cls = WHITE;
  }
  for (const Beacon& b : s.beacons) {
    double t, z;
    if (ray_cylinder(o, d, b.x, b.y, 50.0, 400.0, &t, &z) && t < best) {
      best = t;
      cls = z >= 300 ? b.top : z >= 200 ? b.bottom : WHITE;
    }
  }
  for (const Goal& g : s.goals) {
    const double walls[3][2][3] = {
        {{g.front, g.cy + 400, 0}, {g.front + 300, g.cy + 420, 300}},
        {{g.front, g.cy - 420, 0}, {g.front + 300, g.cy - 400, 300}},
        {{g.front + 300, g.cy - 420, 0}, {g.front + 320, g.cy + 420, 300}},
    };
    for (const auto& w : walls) {
      double t;
      if (cmdash_testing::ray_box(o, d, w[0], w[1], &t) && t > 0 && t < best) {
        best = t;
        cls = g.cls;
      }
    }
  }
  for (const Occluder& b : s.boxes) {
    const double lo[3] = {b.x - b.lx / 2, b.y - b.ly / 2, 0}, hi[3] = {b.x + b.lx / 2, b.y + b.ly / 2, b.h};
    double t;
    if (cmdash_testing::ray_box(o, d, lo, hi, &t) && t > 0 && t < best) {
      best = t;
      const double z = o[2] + t * d[2];
      cls = z > 0.4 * b.h && z < 0.75 * b.h ? RED : WHITE;
    }
  }
  return cls;
}

inline std::vector<std::uint8_t> draw(const cmdash::Camera& cam, const Scene& s) {
  std::vector<std::uint8_t> map(static_cast<std::size_t>(kLandmarkW * kLandmarkH));
  for (int v = 0; v < kLandmarkH; ++v)
    for (int u = 0; u < kLandmarkW; ++u) map[static_cast<std::size_t>(v * kLandmarkW + u)] = cast_landmarks(cam, s, u, v);
  return map;
}

}  // namespace cmdash_testing
