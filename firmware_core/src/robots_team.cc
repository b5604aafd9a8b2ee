// Steps 8-9 of the robot detector (docs/robots.md): the team from convincing red, and the ground
// point under the box's bottom centre.
#include "robots_internal.h"

namespace cmdash {

int robot_team(const ImageView& map, const int bbox[4], double range_mm, double fx, double fy,
               const RobotParams& params, const RobotClasses& classes, int* red_pixels, int* blue_pixels) {
  int red = 0, blue = 0;
  const int u0 = std::max(0, bbox[0]), u1 = std::min(map.width - 1, bbox[2]);
  const int v0 = std::max(0, bbox[1]), v1 = std::min(map.height - 1, bbox[3]);
  for (int v = v0; v <= v1; ++v) {
    const std::uint8_t* r = map.row(v);
    for (int u = u0; u <= u1; ++u) {
      red += r[u] == classes.red;
      blue += r[u] == classes.blue;
    }
  }
  if (red_pixels) *red_pixels = red;
  if (blue_pixels) *blue_pixels = blue;
  const double px_per_mm2 = range_mm > 0 ? (fx / range_mm) * (fy / range_mm) : 0.0;
  const double need = std::max(static_cast<double>(params.min_red_pixels), params.min_red_area_mm2 * px_per_mm2);
  return (red >= need && red >= blue) ? 0 : 1;
}

bool box_ground_point(const Camera& camera, const int bbox[4], double ground[2], double* distance) {
  double x, y;
  if (!camera.ground_point(0.5 * (bbox[0] + bbox[2]), bbox[3], &x, &y)) return false;
  ground[0] = x;
  ground[1] = y;
  *distance = std::hypot(x, y);
  return true;
}

}  // namespace cmdash
