// Steps 6-7 of the robot detector (docs/robots.md): a group's box refined at full resolution, its
// top followed up past the field boundary, and the plausibility checks (dark groups standing or
// hiding the edge, groups past the border, white-only groups, size at range).
#include "robots_internal.h"

namespace cmdash {

using robots_detail::field_like;
using robots_detail::green_or_orange;
using robots_detail::R;

bool RobotDetector::stands(const Group& g, const Camera& camera) const {
  // Its top as high above the ground as a robot at least, were it standing at its foot's distance
  // (horizontal distances from the camera, mm): a ray that meets the ground at r_top passes over
  // the foot's distance r_foot at height h (1 - r_foot / r_top). A flat shadow's top is its far
  // end on the ground, so its height there is low; above the horizon it stands.
  double uf, vf, ut, vt, xf, yf, xt, yt;
  grid_point(0.5 * (g.i0 + g.i1), g.bottom + 0.5, &uf, &vf);
  grid_point(0.5 * (g.i0 + g.i1), g.top - 0.5, &ut, &vt);
  if (!camera.ground_point(uf, vf, &xf, &yf)) return false;
  if (!camera.ground_point(ut, vt, &xt, &yt)) return true;
  const double cx = camera.T[0][3], cy = camera.T[1][3], h = camera.T[2][3];
  const double rf = std::hypot(xf - cx, yf - cy), rt = std::hypot(xt - cx, yt - cy);
  if (rt <= rf) return false;
  return h * (1.0 - rf / rt) >= params_.min_dark_height_mm;
}

bool RobotDetector::past_border(const Group& g) const {
  // Robots stand on the field, in front of its edge: one that reaches up to the edge hides it, so
  // its columns' green starts dip under the field's convex edge. A group reaching the edge whose
  // columns show the edge itself (green starts on the convex edge) stands beyond it: a wall, a
  // person's legs, whatever its colours.
  if (!hull_ok_) return false;
  int on_edge = 0, n = 0;
  for (int i = g.i0; i <= g.i1; ++i) {
    if (green_start_[static_cast<std::size_t>(i)] >= nrows_) continue;
    ++n;
    on_edge += (occluded_[static_cast<std::size_t>(i)] & kDip) == 0;
  }
  return n > 0 && on_edge * 2 > n;
}

RobotDetector::TopScan RobotDetector::scan_top(const Group& g, double range_mm, const Camera& camera) const {
  // Follow robot colours (white, red, blue) up from each touching stretch's top, bridging dark
  // gaps up to top_gap_mm; the background above the field is dark, so the colours end the robot.
  // Never above a robot's height over its foot, and a lone sample (noise) does not extend it.
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  const int budget = std::max(1, static_cast<int>(std::ceil(params_.top_gap_mm * camera.fy / range_mm / params_.grid_step)));
  TopScan ts;
  ts.top = nrows_;
  int j_cap = 0;
  {
    double u, v, x, y;
    grid_point(0.5 * (g.i0 + g.i1), g.bottom + 0.5, &u, &v);
    if (camera.ground_point(u, v, &x, &y)) {
      const double pt[3] = {x, y, 1.3 * params_.robot_height_mm};
      double uu, vv;
      if (camera.project(pt, &uu, &vv)) {
        const double t = (uu - cu_) * nu_ + (vv - cv_) * nv_;
        j_cap = std::max(0, static_cast<int>(std::floor((t - t0_) / params_.grid_step)));
      }
    }
  }
  auto robot_colour = [&](int i, int j) {
    if (j < 0) return false;
    const std::uint8_t r = grid_[j * stride + i];
    return r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue);
  };
  for (int i = g.i0; i <= g.i1; ++i) {
    const Stretch* col = &stretches_[static_cast<std::size_t>(i) * kMaxStretches];
    for (int k = 0; k < nstretch_[static_cast<std::size_t>(i)]; ++k) {
      const Stretch& s = col[k];
      if (!s.touches_top || s.group < 0) continue;
      if (s.top_out) {
        ts.top = std::min(ts.top, static_cast<int>(s.top));
        ts.out = true;
        continue;
      }
      int gap = 0;
      for (int j = s.top - 1; j >= j_cap; --j) {
        const std::uint8_t r = grid_[j * stride + i];
        if (robot_colour(i, j)) {
          const bool lone = gap > 0 && !robot_colour(i, j - 1);
          if (lone) {
            if (++gap > budget) break;
            continue;
          }
          ts.top = std::min(ts.top, j);
          ts.colour = true;
          if (gap > 0) ++ts.evidence;  // a dark part bridged between robot colours
          if (r != R(PixelRole::White)) ++ts.uniform;
          gap = 0;
        } else if (r == R(PixelRole::Dark) || r == R(PixelRole::Unknown)) {
          if (++gap > budget) break;
        } else {
          if (r == R(PixelRole::Out)) {
            ts.top = std::min(ts.top, j + 1);
            ts.out = true;
          } else if (r == R(PixelRole::Landmark) && gap == 0) {
            ++ts.landmark;  // colours end at a beacon's band or a goal
          }
          break;
        }
      }
    }
  }
  ts.evidence += ts.uniform;
  return ts;
}

void RobotDetector::form_box(int gi, const ImageView& map, const Camera& camera) {
  const Group& g = groups_[static_cast<std::size_t>(gi)];
  // The white base of a beacon, under its coloured bands (a robot in front of a goal has its
  // uniform and dark parts too).
  if (g.landmarks * 2 > g.count && g.uniform == 0) return;
  const bool touches = g.touches * 2 >= g.count;
  if (touches && past_border(g)) return;
  if (g.colour < params_.min_colour_fraction * g.samples || g.colour == 0) {
    // Dark: a black or dark grey robot, or a shadow, or the background. Geometry tells them apart:
    // it hides the field's edge (the columns dip under the field's convex boundary), or it stands
    // up from the ground at its own distance.
    int dips = 0;
    for (int i = g.i0; i <= g.i1; ++i) dips += (occluded_[static_cast<std::size_t>(i)] & kDip) != 0;
    const bool hides_edge = touches && dips * 2 >= g.i1 - g.i0 + 1;
    if (!hides_edge && !stands(g, camera)) return;
  }
  double range0, dist0;
  if (!ground_range(0.5 * (g.i0 + g.i1), g.bottom + 0.5, camera, &range0, &dist0)) return;
  int top = g.top;
  bool estimated = false;
  TopScan ts;
  if (touches) {
    ts = scan_top(g, range0, camera);
    if (ts.top < top || ts.out) top = std::min(top, ts.top);
    else estimated = true;  // nothing of the robot's colours above: its top is hidden
  }
  // Only white, below the boundary and above it: a line seen along its length (to the image's
  // edge), a beacon's base under its bands. Robots show their uniform or dark parts.
  if (g.other * 30 < g.samples && ts.evidence == 0) return;  // (a stray dark pixel is noise)
  // A beacon: white up to its coloured bands, and no uniform anywhere.
  if (ts.landmark * 2 > g.count && g.uniform == 0 && ts.uniform == 0) return;

  // The group's grid parallelogram, one sample wider on each side (the true edges lie between
  // the group's outer samples and the field samples beside them), as an image window.
  double wu0 = 1e30, wv0 = 1e30, wu1 = -1e30, wv1 = -1e30;
  const double ci[2] = {g.i0 - 1.0, g.i1 + 1.0};
  const double cj[2] = {top - 1.0, g.bottom + 1.0};
  for (double i : ci)
    for (double j : cj) {
      double u, v;
      grid_point(i, j, &u, &v);
      wu0 = std::min(wu0, u);
      wu1 = std::max(wu1, u);
      wv0 = std::min(wv0, v);
      wv1 = std::max(wv1, v);
    }
  int u0 = std::max(0, static_cast<int>(std::ceil(wu0)));
  int u1 = std::min(width_ - 1, static_cast<int>(std::floor(wu1)));
  int v0 = std::max(0, static_cast<int>(std::ceil(wv0)));
  int v1 = std::min(height_ - 1, static_cast<int>(std::floor(wv1)));
  if (u0 > u1 || v0 > v1) return;

  // Full-resolution edges: a pixel is the robot's when it is an obstacle below the field
  // boundary, or of a robot colour above it (the background there is dark).
  const int need = std::max(1, params_.edge_pixels);
  auto robot_pixel = [&](int u, int v) {
    const std::uint8_t r = role_[map.row(v)[u]];
    if (r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue)) return true;
    return r == R(PixelRole::Dark) && below_boundary(u, v);
  };
  auto row_count = [&](int v, int a, int b) {
    int c = 0;
    for (int u = a; u <= b && c < need; ++u) c += robot_pixel(u, v);
    return c;
  };
  auto col_count = [&](int u, int a, int b) {
    int c = 0;
    for (int v = a; v <= b && c < need; ++v) c += robot_pixel(u, v);
    return c;
  };
  while (v1 > v0 && row_count(v1, u0, u1) < need) --v1;
  while (u0 < u1 && col_count(u0, v0, v1) < need) ++u0;
  while (u1 > u0 && col_count(u1, v0, v1) < need) --u1;
  if (!estimated)
    while (v0 < v1 && row_count(v0, u0, u1) < need) ++v0;

  // Grow over robot colours above the field boundary: a head overhanging the field's edge, a
  // body above legs; no wider than one robot, no higher than a robot stands.
  {
    auto above = [&](int u, int v) {
      const std::uint8_t r = role_[map.row(v)[u]];
      return (r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue)) && !below_boundary(u, v);
    };
    const double max_w = params_.max_robot_extent_mm * camera.fx / range0;
    int vcap = 0;
    const int box0[4] = {u0, v0, u1, v1};
    double g0[2], d0;
    if (box_ground_point(camera, box0, g0, &d0)) {
      const double pt[3] = {g0[0], g0[1], 1.3 * params_.robot_height_mm};
      double uu, vv;
      if (camera.project(pt, &uu, &vv)) vcap = std::max(0, static_cast<int>(std::floor(vv)));
    }
    auto col_above = [&](int u) {
      int c = 0;
      for (int v = v0; v <= v1 && c < need; ++v) c += above(u, v);
      return c;
    };
    // A head overhangs by less than its own width; more is another robot behind this one.
    const int reach = static_cast<int>(params_.overhang_mm * camera.fx / range0);
    const int u0_start = u0, u1_start = u1;
    while (u0 > 0 && u0_start - u0 < reach && u1 - u0 + 1 < max_w && col_above(u0 - 1) >= need) --u0;
    while (u1 < width_ - 1 && u1 - u1_start < reach && u1 - u0 + 1 < max_w && col_above(u1 + 1) >= need) ++u1;
    if (!estimated) {
      auto row_above = [&](int v) {
        int c = 0;
        for (int u = u0; u <= u1 && c < need; ++u) c += above(u, v);
        return c;
      };
      while (v0 > vcap && row_above(v0 - 1) >= need) --v0;
    }
  }

  RobotPercept p;
  p.bbox[0] = u0;
  p.bbox[1] = v0;
  p.bbox[2] = u1;
  p.bbox[3] = v1;
  if (!box_ground_point(camera, p.bbox, p.ground, &p.distance)) return;
  const double gx = p.ground[0], gy = p.ground[1];
  const double range = std::sqrt((gx - camera.T[0][3]) * (gx - camera.T[0][3]) +
                                 (gy - camera.T[1][3]) * (gy - camera.T[1][3]) + camera.T[2][3] * camera.T[2][3]);
  if (estimated) {
    const double pt[3] = {gx, gy, params_.robot_height_mm};
    double u, vt;
    if (camera.project(pt, &u, &vt)) p.bbox[1] = std::max(0, std::min(p.bbox[1], static_cast<int>(std::lround(vt))));
    p.top_estimated = true;
  }
  p.cut = p.bbox[0] == 0 || p.bbox[1] == 0 || p.bbox[2] == width_ - 1 || p.bbox[3] == height_ - 1;
  const bool cut_side = p.bbox[0] == 0 || p.bbox[2] == width_ - 1;
  const bool cut_bottom = p.bbox[3] == height_ - 1;
  const double width_mm = (p.bbox[2] - p.bbox[0] + 1) * range / camera.fx;
  if (width_mm > params_.max_width_mm && !cut_bottom) return;
  if (!cut_side && width_mm < params_.min_width_mm) return;
  const double height_mm = (p.bbox[3] - p.bbox[1] + 1) * range / camera.fy;
  if (height_mm < params_.min_height_mm && p.bbox[1] > 0 && !cut_bottom) return;
  if (height_mm > params_.max_height_mm && p.bbox[1] > 0 && !cut_bottom) return;

  p.columns = g.count;
  p.team = robot_team(map, p.bbox, range, camera.fx, camera.fy, params_, classes_, &p.red_pixels, &p.blue_pixels);
  if (num_candidates_ >= static_cast<int>(candidates_.size())) {
    ++dropped_;
    return;
  }
  candidates_[static_cast<std::size_t>(num_candidates_++)] = p;
}

}  // namespace cmdash
