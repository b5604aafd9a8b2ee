// The ball (docs/robots.md, "The ball"): the best orange region of plausible shape and size.
#include "robots_internal.h"

#include "cmdash/segmentation.h"

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The ray through pixel (u, v) meets the horizontal plane z = height (robot frame) at (x, y);
// `range` is the distance from the camera centre to that point. False when the ray does not
// descend to the plane in front of the camera.
bool ray_to_plane(const Camera& c, double u, double v, double height, double* x, double* y, double* range) {
  const double r_cam[3] = {(u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0};
  double r[3];
  for (int i = 0; i < 3; ++i) r[i] = c.T[i][0] * r_cam[0] + c.T[i][1] * r_cam[1] + c.T[i][2] * r_cam[2];
  const double dz = height - c.T[2][3];
  if (std::fabs(r[2]) < 1e-12) return false;
  const double s = dz / r[2];
  if (s <= 0) return false;
  *x = c.T[0][3] + s * r[0];
  *y = c.T[1][3] + s * r[1];
  *range = s * std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  return true;
}

}  // namespace

void detect_ball(const Region* regions, int head, int width, int height, const Camera& camera,
                 const BallParams& params, BallPercept* out) {
  *out = BallPercept{};
  if (regions == nullptr) return;
  const double rball = 0.5 * params.diameter_mm;
  double best = 0;
  int k = 0;
  for (int idx = head; idx >= 0 && k < params.max_candidates; idx = regions[idx].next, ++k) {
    const Region& r = regions[idx];
    if (r.area < params.min_area) break;  // largest first: the rest are smaller
    const int w = r.x1 - r.x0 + 1, h = r.y1 - r.y0 + 1;
    const bool cut_l = r.x0 == 0, cut_r = r.x1 == width - 1, cut_t = r.y0 == 0, cut_b = r.y1 == height - 1;
    const bool cut = cut_l || cut_r || cut_t || cut_b;
    const double r_box = 0.5 * std::max(w, h);
    const double r_area = std::sqrt(r.area / kPi);
    double u = r.cx, v = r.cy, rad;
    double fill = r.area / (kPi * r_box * r_box);
    const double aspect = static_cast<double>(std::min(w, h)) / std::max(w, h);
    if (!cut && fill >= 0.7 && aspect >= 0.8) {
      rad = std::max(r_area, 0.5);  // a whole disc: its area measures the radius best
    } else {
      // Part of the disc is hidden (image border or an occluder): the longer side is a diameter
      // when less than half is hidden; the centre sits that radius in from the uncut edges.
      rad = r_box;
      if (w >= h) {
        u = 0.5 * (r.x0 + r.x1);
        if (cut_t && !cut_b) v = r.y1 + 0.5 - rad;
        else if (cut_b && !cut_t) v = r.y0 - 0.5 + rad;
      } else {
        v = 0.5 * (r.y0 + r.y1);
        if (cut_l && !cut_r) u = r.x1 + 0.5 - rad;
        else if (cut_r && !cut_l) u = r.x0 - 0.5 + rad;
      }
      if (!cut && aspect < params.min_aspect) continue;
    }
    fill = r.area / (kPi * rad * rad);
    if (fill < params.min_fill) continue;
    double x, y, range;
    if (!ray_to_plane(camera, u, v, rball, &x, &y, &range)) continue;
    const double expected = rball * std::sqrt(camera.fx * camera.fy) / range;
    const double ratio = rad / expected;
    if (ratio < params.min_size_ratio || ratio > params.max_size_ratio) continue;
    const double size_q = ratio < 1 ? ratio : 1.0 / ratio;
    const double score = std::min(1.0, fill) * (cut ? 0.8 : aspect) * std::sqrt(size_q);
    const double merit = score * std::sqrt(static_cast<double>(r.area));
    if (merit <= best) continue;
    best = merit;
    out->found = true;
    out->u = u;
    out->v = v;
    out->radius_px = rad;
    out->ground[0] = x;
    out->ground[1] = y;
    out->distance = std::hypot(x, y);
    out->area = r.area;
    out->score = score;
    out->cut = cut;
  }
}

}  // namespace cmdash
