// Helpers shared by the line stage's steps (src/lines*.cc): constants, pixel codes, small geometry.
// Internal to the core; one copy per translation unit (an anonymous namespace of inline functions).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>

#include "cmdash/lines.h"

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Pixel codes in the padded buffer.
constexpr std::uint8_t kVoid = 0, kWhite = 1, kGreen = 2, kOther = 3, kUnknown = 4;

// The most scanlines a thin-line chain may skip (LineParams::thin_max_gap is clamped to it).
constexpr int kMaxChainGap = 3;

// Crack directions: 0 +u, 1 +v, 2 -u, 3 -v. White is on the right-hand side of every traced crack
// (rotate the direction by +90 degrees in image coordinates, v down).
constexpr int kStepX[4] = {1, 0, -1, 0};
constexpr int kStepY[4] = {0, 1, 0, -1};
// The two pixels ahead of corner (i, j) heading d (corner (i, j) is pixel (i, j)'s top-left corner):
// front-left, which is also the outside pixel of the crack (i, j, d), and front-right, its white pixel.
constexpr int kFLx[4] = {0, 0, -1, -1}, kFLy[4] = {-1, 0, 0, -1};
constexpr int kFRx[4] = {0, -1, -1, 0}, kFRy[4] = {0, 0, -1, -1};
// Twice the crack's midpoint relative to (2i, 2j).
constexpr int kMidX[4] = {0, -1, -2, -1}, kMidY[4] = {-1, 0, -1, -2};

// sqrt(x^2 + y^2) without libm hypot's overflow care (slow, and the values here are small).
inline double len2(double x, double y) { return std::sqrt(x * x + y * y); }

// An unwrapped contour index (0 <= k <= 2n) into 0..n-1.
inline int wrap_index(int k, int n) { return k < n ? k : k < 2 * n ? k - n : k - 2 * n; }

struct Sums {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  void add(double x, double y) {
    n += 1;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
  }
  void add(const Sums& o) {
    n += o.n;
    sx += o.sx;
    sy += o.sy;
    sxx += o.sxx;
    sxy += o.sxy;
    syy += o.syy;
  }
};

// Total-least-squares line of a point cloud: centroid, unit direction, RMS residual.
inline void fit_line(const Sums& s, double* mx, double* my, double* dx, double* dy, double* rms) {
  const double n = std::max(s.n, 1.0);
  *mx = s.sx / n;
  *my = s.sy / n;
  const double cxx = s.sxx / n - *mx * *mx, cxy = s.sxy / n - *mx * *my, cyy = s.syy / n - *my * *my;
  const double th = 0.5 * std::atan2(2 * cxy, cxx - cyy);
  *dx = std::cos(th);
  *dy = std::sin(th);
  const double h = 0.5 * (cxx + cyy), q = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
  *rms = std::sqrt(std::max(h - q, 0.0));
}

inline double angle_between(double ax, double ay, double bx, double by) {
  return std::atan2(ax * by - ay * bx, ax * bx + ay * by);
}

inline bool ground(const Camera& cam, double u, double v, double* x, double* y) { return cam.ground_point(u, v, x, y); }

// (u, v) inside box B grown by `margin` px on every side.
inline bool inside(const ImageBox& B, double u, double v, double margin = 0.0) {
  return u >= B.u0 - margin && u <= B.u1 + margin && v >= B.v0 - margin && v <= B.v1 + margin;
}

// (u, v) inside any of the n boxes (grown by `margin`).
inline bool inside_any(const ImageBox* boxes, int n, double u, double v, double margin = 0.0) {
  for (int q = 0; q < n; ++q)
    if (inside(boxes[q], u, v, margin)) return true;
  return false;
}

inline bool project_ground(const Camera& cam, double x, double y, double* u, double* v) {
  const double p[3] = {x, y, 0.0};
  return cam.project(p, u, v);
}

// End k of percept P at image point (u, v), with its ground point (P.has_robot cleared when off the ground).
inline void set_line_end(const Camera& cam, LinePercept& P, int k, double u, double v) {
  P.image[k][0] = static_cast<float>(u);
  P.image[k][1] = static_cast<float>(v);
  double x = 0, y = 0;
  if (!cam.ground_point(u, v, &x, &y)) P.has_robot = false;
  P.robot[k][0] = static_cast<float>(x);
  P.robot[k][1] = static_cast<float>(y);
}

}  // namespace

}  // namespace cmdash
