// The robot tests' tiny scene (test_robots.cc, test_robots_steps.cc): a carpet with lines on black,
// upright boxes for robots, an orange sphere for the ball, cast through an ERS-7 camera, so the
// truth boxes and ground points follow from the camera pose.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "cmdash/robots.h"
#include "ers7_camera.h"
#include "raycast.h"

namespace robots_scene {

using cmdash::Camera;

constexpr double kPi = 3.14159265358979323846;
constexpr int kW = 208, kH = 160;
constexpr std::uint8_t NONE = 0, GREEN = 1, WHITE = 2, ORANGE = 3, YELLOW = 4, SKY = 5, PINK = 6, RED = 7, BLUE = 8,
                       BLACK = 9;

using cmdash_testing::ers7_camera;

struct Box {  // an upright robot: ground centre (x, y), size (mm), uniform class
  double x, y, lx, ly, h;
  std::uint8_t uniform;
  int kind = 0;  // 0 a robot, 1 a beacon (white base, pink band), 2 a goal wall (yellow), 3 a black robot
};

struct Scene {
  std::vector<Box> robots;
  double carpet_x = 2900;      // carpet extends to |x| <= carpet_x, |y| <= carpet_y (robot frame)
  double carpet_y = 2000;
  std::vector<double> line_x;  // lines across the view at these x (25 mm wide)
  std::vector<double> line_y;  // lines along the view at these y
  bool ball = false;
  double bx = 0, by = 0;
};

// The class seen by the ray through pixel (u, v), and which robot (or -1).
inline std::uint8_t cast(const Camera& c, const Scene& s, double u, double v, int* hit_robot) {
  double o[3], d[3];
  cmdash_testing::pixel_ray(c, u, v, o, d);
  double best = 1e30;
  std::uint8_t cls = BLACK;
  *hit_robot = -1;
  for (std::size_t k = 0; k < s.robots.size(); ++k) {
    const Box& b = s.robots[k];
    const double lo[3] = {b.x - b.lx / 2, b.y - b.ly / 2, 0}, hi[3] = {b.x + b.lx / 2, b.y + b.ly / 2, b.h};
    double t0 = 0;
    if (cmdash_testing::ray_box(o, d, lo, hi, &t0) && t0 < best) {
      best = t0;
      const double z = o[2] + t0 * d[2];
      // A uniform band across the middle of the body, white above and dark legs below.
      if (b.kind == 1) cls = z > 0.5 * b.h ? PINK : WHITE;
      else if (b.kind == 2) cls = YELLOW;
      else if (b.kind == 3) cls = BLACK;
      else cls = z > 0.75 * b.h ? WHITE : z > 0.4 * b.h ? b.uniform : z > 0.15 * b.h ? WHITE : BLACK;
      *hit_robot = static_cast<int>(k);
    }
  }
  if (s.ball) {
    const double centre[3] = {s.bx, s.by, 42.5};  // the ball rests on the carpet, radius 42.5 mm
    double t = 0;
    if (cmdash_testing::ray_sphere(o, d, centre, 42.5, &t) && t > 0 && t < best) {
      best = t;
      cls = ORANGE;
      *hit_robot = -1;
    }
  }
  if (d[2] < 0) {
    const double t = -o[2] / d[2];
    if (t < best) {
      const double x = o[0] + t * d[0], y = o[1] + t * d[1];
      *hit_robot = -1;
      if (std::fabs(x) <= s.carpet_x && std::fabs(y) <= s.carpet_y) {
        cls = GREEN;
        for (double lx : s.line_x)
          if (std::fabs(x - lx) <= 12.5) cls = WHITE;
        for (double ly : s.line_y)
          if (std::fabs(y - ly) <= 12.5 && x > 200) cls = WHITE;
      } else {
        cls = BLACK;
      }
    }
  }
  return cls;
}

struct Truth {
  int bbox[4];
};

inline std::vector<std::uint8_t> render(const Camera& c, const Scene& s, std::vector<Truth>* truth) {
  std::vector<std::uint8_t> m(kW * kH);
  std::vector<Truth> t(s.robots.size(), Truth{{kW, kH, -1, -1}});
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      int hit;
      m[v * kW + u] = cast(c, s, u, v, &hit);
      if (hit >= 0) {
        int* b = t[static_cast<std::size_t>(hit)].bbox;
        b[0] = std::min(b[0], u);
        b[1] = std::min(b[1], v);
        b[2] = std::max(b[2], u);
        b[3] = std::max(b[3], v);
      }
    }
  if (truth) *truth = t;
  return m;
}

inline double iou(const int a[4], const int b[4]) {
  const int iw = std::min(a[2], b[2]) - std::max(a[0], b[0]) + 1;
  const int ih = std::min(a[3], b[3]) - std::max(a[1], b[1]) + 1;
  if (iw <= 0 || ih <= 0) return 0;
  const double inter = static_cast<double>(iw) * ih;
  const double aa = static_cast<double>(a[2] - a[0] + 1) * (a[3] - a[1] + 1);
  const double bb = static_cast<double>(b[2] - b[0] + 1) * (b[3] - b[1] + 1);
  return inter / (aa + bb - inter);
}

inline cmdash::ImageView view(const std::vector<std::uint8_t>& m) { return cmdash::make_view(m.data(), kW, kH, 1); }

inline const cmdash::RobotPercept* best_match(const cmdash::RobotDetector& det, const int bbox[4], double* best_iou) {
  const cmdash::RobotPercept* best = nullptr;
  *best_iou = 0;
  for (int k = 0; k < det.num_robots(); ++k) {
    const double q = iou(det.robots()[k].bbox, bbox);
    if (q > *best_iou) {
      *best_iou = q;
      best = &det.robots()[k];
    }
  }
  return best;
}

}  // namespace robots_scene
