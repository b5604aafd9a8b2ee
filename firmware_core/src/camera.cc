#include "cmdash/camera.h"

#include <cmath>

namespace cmdash {

bool Camera::project(const double p[3], double* u, double* v) const {
  // camera = R^T (p - t)
  const double d[3] = {p[0] - T[0][3], p[1] - T[1][3], p[2] - T[2][3]};
  double c[3];
  for (int i = 0; i < 3; ++i) c[i] = T[0][i] * d[0] + T[1][i] * d[1] + T[2][i] * d[2];
  if (c[2] <= 1e-9) return false;
  *u = fx * c[0] / c[2] + cx;
  *v = fy * c[1] / c[2] + cy;
  return true;
}

bool Camera::ground_point(double u, double v, double* x, double* y) const {
  const double c[3] = {(u - cx) / fx, (v - cy) / fy, 1.0};
  double r[3];
  for (int i = 0; i < 3; ++i) r[i] = T[i][0] * c[0] + T[i][1] * c[1] + T[i][2] * c[2];
  if (r[2] >= -1e-12) return false;
  const double s = -T[2][3] / r[2];
  if (s <= 0) return false;
  *x = T[0][3] + s * r[0];
  *y = T[1][3] + s * r[1];
  return true;
}

bool Camera::horizon(double* u0, double* v0, double* du, double* dv) const {
  // The horizon is the set of image points whose ray is horizontal: n . ray = 0, n the robot z
  // axis in camera coordinates. With ray = ((u-cx)/fx, (v-cy)/fy, 1): a*(u-cx) + b*(v-cy) + c = 0.
  const double nx = T[2][0], ny = T[2][1], nz = T[2][2];
  const double a = nx / fx, b = ny / fy, c = nz;
  const double norm = std::hypot(a, b);
  if (norm < 1e-12) return false;
  // Closest point of the line to the principal point.
  const double t = -c / (norm * norm);
  *u0 = cx + a * t;
  *v0 = cy + b * t;
  // Direction along the line, oriented so that "below" (ground side) is to its right in image
  // coordinates (v down).
  *du = b / norm;
  *dv = -a / norm;
  if (below_horizon(*u0 - *dv, *v0 + *du) < 0) {
    *du = -*du;
    *dv = -*dv;
  }
  return true;
}

double Camera::below_horizon(double u, double v) const {
  const double nx = T[2][0], ny = T[2][1], nz = T[2][2];
  const double a = nx / fx, b = ny / fy;
  const double norm = std::hypot(a, b);
  if (norm < 1e-12) return nz < 0 ? 1e9 : -1e9;
  // The ray's robot-frame z component: negative means it descends towards the ground.
  const double rz = a * (u - cx) + b * (v - cy) + nz;
  return -rz / norm;
}

}  // namespace cmdash
