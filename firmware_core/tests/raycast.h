// Ray casting for the hand-built class maps of the robot tests and benchmark (not part of the core).
#pragma once
#include <algorithm>
#include <cmath>

#include "cmdash/camera.h"

namespace cmdash_testing {

// The ray through pixel (u, v): origin `o` (the camera centre) and direction `d`, robot frame (mm).
inline void pixel_ray(const cmdash::Camera& c, double u, double v, double o[3], double d[3]) {
  const double rc[3] = {(u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0};
  for (int i = 0; i < 3; ++i) d[i] = c.T[i][0] * rc[0] + c.T[i][1] * rc[1] + c.T[i][2] * rc[2];
  for (int i = 0; i < 3; ++i) o[i] = c.T[i][3];
}

// Slab test of the ray o + t d (t >= 0) against the axis-aligned box [lo, hi]; `t_enter` is where it enters.
inline bool ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3], double* t_enter) {
  double t0 = 0, t1 = 1e30;
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(d[a]) < 1e-12) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  *t_enter = t0;
  return true;
}

// The ray o + t d against the sphere of radius r about c: `t_enter` is the nearer crossing (which may be
// behind the origin, t < 0); false when the ray misses.
inline bool ray_sphere(const double o[3], const double d[3], const double c[3], double r, double* t_enter) {
  const double oc[3] = {o[0] - c[0], o[1] - c[1], o[2] - c[2]};
  const double a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  const double b = 2 * (oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2]);
  const double disc = b * b - 4 * a * (oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - r * r);
  if (disc < 0) return false;
  *t_enter = (-b - std::sqrt(disc)) / (2 * a);
  return true;
}

}  // namespace cmdash_testing
