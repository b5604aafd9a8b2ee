#include "cmdash/ball_view.h"

#include <cmath>

namespace cmdash {

bool ball_image(const Camera& cam, double x, double y, const BallViewParams& p, double* u, double* v,
                double* radius_px) {
  const double pt[3] = {x, y, p.ball_radius};
  if (!cam.project(pt, u, v)) return false;
  // Depth along the optical axis: the camera-frame z of the point.
  const double d[3] = {x - cam.T[0][3], y - cam.T[1][3], p.ball_radius - cam.T[2][3]};
  const double z = cam.T[0][2] * d[0] + cam.T[1][2] * d[1] + cam.T[2][2] * d[2];
  if (!(z > 1e-6)) return false;
  *radius_px = 0.5 * (cam.fx + cam.fy) * p.ball_radius / z;
  return true;
}

bool ball_in_view(const Camera& cam, double x, double y, const BallViewParams& p) {
  double u = 0, v = 0, r = 0;
  if (!ball_image(cam, x, y, p, &u, &v, &r)) return false;
  if (r < p.min_radius_px) return false;
  const double m = p.margin_px;
  return u >= -0.5 + m && u <= cam.width - 0.5 - m && v >= -0.5 + m && v <= cam.height - 0.5 - m;
}

NoiseState unseen_noise_state(const Camera& cam, double x, double y, const SeenRobot* robots, int n_robots,
                              const BallViewParams& p) {
  double u = 0, v = 0, r = 0;
  if (!ball_in_view(cam, x, y, p) || !ball_image(cam, x, y, p, &u, &v, &r)) return NoiseState::OutOfView;
  const double dist = std::hypot(x, y);
  for (int i = 0; i < n_robots; ++i) {
    const SeenRobot& s = robots[i];
    if (u >= s.u0 - 0.5 && u <= s.u1 + 0.5 && v >= s.v0 - 0.5 && v <= s.v1 + 0.5 && s.distance < dist)
      return NoiseState::Occluded;
  }
  return NoiseState::InViewUnseen;
}

}  // namespace cmdash
