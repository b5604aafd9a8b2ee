// The ERS-7 camera of the core's hand-built test and benchmark frames (not part of the core).
#pragma once
#include <cmath>

#include "cmdash/camera.h"

namespace cmdash_testing {

// The ERS-7's 208 x 160 camera at (x0, 0, height) mm in the robot frame, panned by `pan`, tilted down by
// `tilt` and rolled by `roll` (rad), with T_robot_camera as cmdash_tools.model.camera.camera_pose builds it.
inline cmdash::Camera ers7_camera(double height, double tilt, double pan = 0, double roll = 0, double x0 = 0) {
  constexpr double kPi = 3.14159265358979323846;
  auto mul = [](const double a[3][3], const double b[3][3], double c[3][3]) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        c[i][j] = 0;
        for (int k = 0; k < 3; ++k) c[i][j] += a[i][k] * b[k][j];
      }
  };
  const double rz[3][3] = {{std::cos(pan), -std::sin(pan), 0}, {std::sin(pan), std::cos(pan), 0}, {0, 0, 1}};
  const double ry[3][3] = {{std::cos(tilt), 0, std::sin(tilt)}, {0, 1, 0}, {-std::sin(tilt), 0, std::cos(tilt)}};
  const double lv[3][3] = {{0, 0, 1}, {-1, 0, 0}, {0, -1, 0}};  // a level camera: z forward, x right, y down
  const double rr[3][3] = {{std::cos(roll), -std::sin(roll), 0}, {std::sin(roll), std::cos(roll), 0}, {0, 0, 1}};
  double a[3][3], b[3][3], r[3][3];
  mul(rz, ry, a);
  mul(a, lv, b);
  mul(b, rr, r);
  cmdash::Camera c;
  c.width = 208;
  c.height = 160;
  c.fx = 104 / std::tan(28.45 * kPi / 180);
  c.fy = 80 / std::tan(22.6 * kPi / 180);
  c.cx = 103.5;
  c.cy = 79.5;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c.T[i][j] = r[i][j];
  c.T[0][3] = x0;
  c.T[1][3] = 0;
  c.T[2][3] = height;
  return c;
}

}  // namespace cmdash_testing
