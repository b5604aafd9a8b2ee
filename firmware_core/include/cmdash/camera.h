// The camera model on the onboard side: a pinhole with a pose T_robot_camera (docs/formats.md).
// Camera frame is OpenCV's (x right, y down, z forward); robot frame x forward, y left, z up; mm.
#pragma once

namespace cmdash {

struct Camera {
  int width = 208;
  int height = 160;
  double fx = 0, fy = 0, cx = 103.5, cy = 79.5;
  double T[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};  // T_robot_camera

  // Robot-frame point (mm) to pixel (u, v). Returns false when the point is behind the camera.
  bool project(const double robot[3], double* u, double* v) const;
  // Pixel (u, v) to the ground plane z = 0 in the robot frame. False when the ray does not hit
  // the ground in front of the camera.
  bool ground_point(double u, double v, double* x, double* y) const;
  // The horizon (the image of the ground plane at infinity) as
  // a point (u0, v0) on it and a unit direction (du, dv). False when the camera looks straight
  // down or up so that no horizon is in the image plane.
  bool horizon(double* u0, double* v0, double* du, double* dv) const;
  // Signed distance (pixels) of (u, v) below the horizon: > 0 means the pixel sees the ground.
  double below_horizon(double u, double v) const;
};

}  // namespace cmdash
