// Goals and their posts: steps 1-4 of the goal part of landmarks.h.
#include <algorithm>
#include <cmath>

#include "cmdash/landmarks.h"

namespace cmdash {

void LandmarkDetector::find_goal(const Segmenter& seg, const Camera& camera, int cls, LandmarkColor color) {
  if (cls < 0 || cls > 255) return;
  // Step 1: the largest region of the colour that is no beacon band, and those of its colour that join it.
  int largest = -1;
  int n = 0;
  for (int i = seg.class_head(cls); i >= 0 && n < params_.max_band_regions * 4; i = seg.region(i).next, ++n) {
    if (!used(i)) {
      largest = i;
      break;
    }
  }
  if (largest < 0 || seg.region(largest).area < params_.min_goal_area) return;
  const Region& L = seg.region(largest);
  GoalPercept g;
  g.color = color;
  g.bbox[0] = L.x0;
  g.bbox[1] = L.y0;
  g.bbox[2] = L.x1;
  g.bbox[3] = L.y1;
  g.area = 0;
  const int join = std::max(2, static_cast<int>(std::ceil(params_.goal_region_share * L.area)));
  n = 0;
  for (int i = seg.class_head(cls); i >= 0 && n < params_.max_band_regions * 4; i = seg.region(i).next, ++n) {
    const Region& r = seg.region(i);
    if (r.area < join) break;
    if (used(i)) continue;
    // Pieces of the goal beside a robot in front of it overlap the largest piece's rows.
    if (r.y1 < L.y0 || r.y0 > L.y1) continue;
    g.bbox[0] = std::min(g.bbox[0], r.x0);
    g.bbox[1] = std::min(g.bbox[1], r.y0);
    g.bbox[2] = std::max(g.bbox[2], r.x1);
    g.bbox[3] = std::max(g.bbox[3], r.y1);
    g.area += r.area;
  }
  // A goal is taller than the camera is high: it crosses the horizon (or leaves the image upwards).
  const double um = 0.5 * (g.bbox[0] + g.bbox[2]);
  if (camera.below_horizon(um, g.bbox[3] + 0.5) <= 0) return;
  if (g.bbox[1] > 0 && camera.below_horizon(um, g.bbox[1] - 0.5) >= 0) return;
  // Step 2: per column, the goal's lowest and highest pixel, the carpet below, a free top.
  for (int u = g.bbox[0]; u <= g.bbox[2]; ++u) {
    const std::size_t k = static_cast<std::size_t>(u);
    bottom_[k] = top_[k] = -1;
    contact_[k] = top_ok_[k] = 0;
    for (int v = g.bbox[3]; v >= g.bbox[1]; --v)
      if (map_->row(v)[u] == cls) {
        bottom_[k] = v;
        break;
      }
    if (bottom_[k] < 0) continue;
    for (int v = g.bbox[1]; v <= g.bbox[3]; ++v)
      if (map_->row(v)[u] == cls) {
        top_[k] = v;
        break;
      }
    contact_[k] = carpet_below(u, bottom_[k], camera);
    top_ok_[k] = top_[k] > 0 && map_->row(top_[k] - 1)[u] != cls;
  }
  // Steps 3-4: a post at each end; one post when both ends find the same.
  PostPercept a, b;
  const bool fa = find_post(g, true, camera, &a);
  const bool fb = find_post(g, false, camera, &b);
  // A goal's posts stand post_spacing_mm apart: two found much nearer are one post seen twice
  // (keep the nearer, the lower in the image).
  const bool same = fa && fb && std::hypot(a.ground[0] - b.ground[0], a.ground[1] - b.ground[1]) < 0.5 * params_.post_spacing_mm;
  if (same) {
    // A post stands on the goal line's outer edge; the far end of a side wall seen broadside (its
    // back corner, on the goal's floor or beyond the carpet) does not: keep the one on the line,
    // else the nearer.
    const bool la = on_goal_line(a), lb = on_goal_line(b);
    g.posts[g.num_posts++] = la != lb ? (la ? a : b) : a.distance <= b.distance ? a : b;
  } else {
    if (fa) g.posts[g.num_posts++] = a;
    if (fb) g.posts[g.num_posts++] = b;
  }
  if (num_goals_ >= static_cast<int>(goals_.size())) {
    ++dropped_;
    return;
  }
  goals_[static_cast<std::size_t>(num_goals_++)] = g;
}

// Whether the ground follows below pixel (u, v): within contact_search_px unnamed pixels and a field
// line's white (the goal line runs along the posts' front, their base on its outer edge), green. The
// line's white is at most as many rows as a line_width_mm strip of ground there, along the view (a
// line crossing the view), and a mixed pixel at each edge; or, where it shows more rows (a line seen
// obliquely), a strip of ground at most line_width_mm wide across its own direction (white_is_line):
// a robot's white in front of a post is taller and is neither.
bool LandmarkDetector::carpet_below(int u, int v, const Camera& camera) const {
  int line_rows = 1;
  double gx, gy;
  if (camera.ground_point(u, v + 0.5, &gx, &gy)) {
    const double dx = gx - camera.T[0][3], dy = gy - camera.T[1][3], r = std::hypot(dx, dy);
    const double s = r > params_.line_width_mm ? (r - params_.line_width_mm) / r : 0.0;
    const double q[3] = {camera.T[0][3] + s * dx, camera.T[1][3] + s * dy, 0.0};
    double qu, qv;
    if (camera.project(q, &qu, &qv) && qv > v) line_rows = static_cast<int>(std::ceil(qv - (v + 0.5))) + 2;
    else line_rows = height_;  // the strip reaches under the camera: all the rows below
  }
  int unnamed = 0, white = 0;
  for (int r = v + 1; r < height_; ++r) {
    const int c = map_->row(r)[u];
    if (c == classes_.green) return white <= line_rows || white_is_line(u, v, r - 1, camera);
    if (c == 0 && ++unnamed <= params_.contact_search_px) continue;
    if (c == classes_.white) {
      ++white;
      continue;
    }
    return false;
  }
  return false;
}

// The white row of column u' at or near row r0 whose next row down is green: the lower edge of a
// band of white that row r0 of a neighbouring column ends (searched up to `reach` rows either way).
int LandmarkDetector::white_lower_edge(int u, int r0, int reach) const {
  if (u < 0 || u >= width_) return -1;
  for (int d = 0; d <= reach; ++d)
    for (int r : {r0 + d, r0 - d}) {
      if (r < 0 || r + 1 >= height_) continue;
      if (map_->row(r)[u] == classes_.white && map_->row(r + 1)[u] == classes_.green) return r;
    }
  return -1;
}

// Whether the white below a goal's lowest pixel (u, v), down to row e, is a field line's strip:
// the goal line passes under the post, so its lower edge runs on in the columns beside; through
// their ground points it gives the line's direction, and across that direction the white must be at
// most line_width_mm wide on the ground, less a mixed pixel at each edge. The line's direction
// comes from the image, not from a pose: however obliquely the line is seen, its strip is narrow.
bool LandmarkDetector::white_is_line(int u, int v, int e, const Camera& camera) const {
  const int rows = e - v;
  const int k = 3;  // columns either side: the edge's direction over a few pixels of jagged border
  const int ea = white_lower_edge(u - k, e, rows * k + 1), eb = white_lower_edge(u + k, e, rows * k + 1);
  double p[3][2];
  int n = 0;
  const int us[3] = {u - k, u, u + k}, es[3] = {ea, e, eb};
  for (int i = 0; i < 3; ++i) {
    if (es[i] < 0) continue;
    if (!camera.ground_point(us[i], es[i] + 0.5, &p[n][0], &p[n][1])) return false;
    ++n;
  }
  if (n < 2 || (ea < 0 && eb < 0)) return false;
  const double lx = p[n - 1][0] - p[0][0], ly = p[n - 1][1] - p[0][1], ll = std::hypot(lx, ly);
  if (ll < 1e-6) return false;
  // The strip's extent across the line: from the goal's lowest pixel's lower border to the white's
  // lower edge, a pixel in from each (mixed pixels at the line's edges).
  double tx, ty, bx, by;
  if (!camera.ground_point(u, v + 1.5, &tx, &ty) || !camera.ground_point(u, e - 0.5, &bx, &by)) return false;
  const double across = std::fabs((tx - bx) * ly - (ty - by) * lx) / ll;
  return across <= params_.line_width_mm;
}

// Whether a field line's white lies at a post's foot: in the two rows below its base, under it or
// beside it (a line seen obliquely passes the post's corner).
bool LandmarkDetector::on_goal_line(const PostPercept& p) const {
  const int u = static_cast<int>(std::lround(p.image[0])), v = static_cast<int>(std::lround(p.image[1] + 0.5));
  for (int r = v; r <= v + 1 && r < height_; ++r)
    for (int c = std::max(u - 3, 0); c <= std::min(u + 3, width_ - 1); ++c)
      if (r >= 0 && map_->row(r)[c] == classes_.white) return true;
  return false;
}

// Whether the first named class below pixel (u, v), past at most contact_search_px unnamed pixels,
// is the ground's: green or white.
bool LandmarkDetector::ground_colour_below(int u, int v) const {
  int unnamed = 0;
  for (int r = v + 1; r < height_; ++r) {
    const int c = map_->row(r)[u];
    if (c == 0 && ++unnamed <= params_.contact_search_px) continue;
    return c == classes_.green || c == classes_.white;
  }
  return false;
}

// The goal's nearness in column k: its image height (base and top both in view) or its lowest pixel.
int LandmarkDetector::outline_metric(std::size_t k, bool extent) const {
  return extent ? bottom_[k] - top_[k] + 1 : bottom_[k];
}

// The post's columns p0 (outermost) .. p1 among the goal's nearest ones. The post's front face is
// goal_wall_mm wide; a run of columns about the nearest with the same lowest row that is wider than
// that face at its range (and a pixel of quantisation each side) is not one post: part of it is a
// side wall's face seen nearly broadside, receding too slowly to rise a pixel. The post is then one
// end of the run: where the image cuts the run's outer end the wall goes on out of view and the post
// is its inner end; where the goal's outline ends beyond the outer end (the silhouette's edge), the
// outer end; else the end where the outline steps back farther (into the goal's mouth: the inner
// faces and the back wall lie deeper), the outer face receding smoothly from the other.
void LandmarkDetector::post_columns(const GoalPercept& g, int step, int best, bool extent, const Camera& camera, int* p0,
                                    int* p1) const {
  (void)best;
  (void)extent;
  int lo = std::min(*p0, *p1), hi = std::max(*p0, *p1);
  int base = -1;
  for (int u = lo; u <= hi; ++u) base = std::max(base, bottom_[static_cast<std::size_t>(u)]);
  auto near_best = [&](int u) {
    if (u < g.bbox[0] || u > g.bbox[2]) return false;
    const std::size_t k = static_cast<std::size_t>(u);
    return contact_[k] && bottom_[k] == base;
  };
  while (near_best(lo - 1)) --lo;
  while (near_best(hi + 1)) ++hi;
  const int um = (*p0 + *p1) / 2;
  double bx, by;
  if (!camera.ground_point(um, bottom_[static_cast<std::size_t>(um)] + 0.5, &bx, &by)) return;
  const double r = std::max(std::hypot(bx - camera.T[0][3], by - camera.T[1][3]), 1.0);
  const double face_px = camera.fx * params_.goal_wall_mm / r;
  if (hi - lo + 1 <= face_px + 2.0) return;
  const int outer = step > 0 ? lo : hi, inner = step > 0 ? hi : lo;
  const int beyond = outer - step;
  const bool goal_beyond = beyond >= g.bbox[0] && beyond <= g.bbox[2] && bottom_[static_cast<std::size_t>(beyond)] >= 0;
  int end = outer;
  if (outer == 0 || outer == width_ - 1) end = inner;
  else if (goal_beyond && outline_step(g, inner, step) > outline_step(g, outer, -step)) end = inner;
  const int n = std::max(1, static_cast<int>(std::lround(face_px)));
  if (end == outer) {
    *p0 = outer;
    *p1 = outer + step * (n - 1);
  } else {
    *p1 = inner;
    *p0 = inner - step * (n - 1);
  }
}

// How far the goal's outline steps back (rows its lowest pixel rises) within two columns past column
// u in direction dir, over columns where the goal meets the carpet (a robot in front is no step): 0
// where the goal ends there or the image does.
int LandmarkDetector::outline_step(const GoalPercept& g, int u, int dir) const {
  int step = 0;
  const int b = bottom_[static_cast<std::size_t>(u)];
  for (int j = 1; j <= 2; ++j) {
    const int uj = u + j * dir;
    if (uj < g.bbox[0] || uj > g.bbox[2]) break;
    const std::size_t kj = static_cast<std::size_t>(uj);
    if (bottom_[kj] >= 0 && contact_[kj]) step = std::max(step, b - bottom_[kj]);  // not above a robot
  }
  return step;
}

bool LandmarkDetector::find_post(const GoalPercept& g, bool left, const Camera& camera, PostPercept* out) const {
  const int u_begin = left ? g.bbox[0] : g.bbox[2], u_end = left ? g.bbox[2] : g.bbox[0], step = left ? 1 : -1;
  // The post is the goal's nearest part at that end. Where every column's top is in the image, the
  // goal's image height (300 mm over the range) shows it best: the base and the top both recede
  // towards the back; else the base alone (nearer = lower in the image).
  bool extent = true;
  for (int u = g.bbox[0]; u <= g.bbox[2] && extent; ++u) {
    const std::size_t k = static_cast<std::size_t>(u);
    if (bottom_[k] >= 0 && contact_[k] && !top_ok_[k]) extent = false;
  }
  auto metric = [&](std::size_t k) { return outline_metric(k, extent); };
  // Outwards of a post only the side wall's outer face can show, at most the goal's depth long and
  // receding from the post: the post lies within that depth's image width (at the post's range) of
  // the goal's end. Where the image cuts the goal, its end is out of view and the scan is not bounded.
  const bool cut = u_begin == 0 || u_begin == width_ - 1;
  double reach = 1e30;  // columns from the end the post may lie, at the best column's range
  int best = -1, p0 = -1, p1 = -1;  // the best column's metric and its columns (p0 the outermost)
  bool fell = false;                // the outline was seen to recede past the best
  for (int u = u_begin; u != u_end + step; u += step) {
    if (std::abs(u - u_begin) > reach) break;
    const std::size_t k = static_cast<std::size_t>(u);
    if (bottom_[k] < 0 || !contact_[k]) continue;  // hidden (a robot in front) or no goal there
    const int m = metric(k);
    const double rise = std::max(params_.post_rise_px, params_.post_rise_rel * (extent ? best : g.bbox[3] - g.bbox[1] + 1));
    // Equal image heights (a pixel of noise at the top) are told apart by the base: the nearer is lower.
    const bool lower = extent && m == best && p1 >= 0 && std::abs(u - p1) > 1 && bottom_[k] > bottom_[static_cast<std::size_t>(p1)];
    if (m > best || lower) {
      best = m;
      p0 = p1 = u;
      double gx, gy;
      if (!cut && camera.ground_point(u, bottom_[k] + 0.5, &gx, &gy)) {
        const double r = std::hypot(gx - camera.T[0][3], gy - camera.T[1][3]);
        reach = camera.fx * (params_.goal_depth_mm + params_.goal_wall_mm) / std::max(r, 1.0) + 1.0;
      }
    } else if (m == best && std::abs(u - p1) <= 1) {
      p1 = u;
    } else if (best >= 0 && m < best - rise) {
      fell = true;
      break;
    }
  }
  if (best < 0) return false;
  post_columns(g, step, best, extent, camera, &p0, &p1);
  // The base row of the post's columns: the lowest of them.
  int vbase = -1;
  for (int u = std::min(p0, p1); u <= std::max(p0, p1); ++u) vbase = std::max(vbase, bottom_[static_cast<std::size_t>(u)]);
  // Beside the post, outwards, the carpet: not the image's edge, not something in front.
  // A post at the image's edge may go on beyond it (the goal's nearest part is then out of view).
  if (std::min(p0, p1) == 0 || std::max(p0, p1) == width_ - 1) return false;
  const int uo = p0 - step;
  if (uo < 0 || uo >= width_) return false;
  // The post is the nearest part at its end, so the outline must be seen to recede on both sides
  // of it: inwards, within two columns (one may be lost to noise), the goal ends on the ground's
  // colours, green or a line's white however long (a line seen obliquely), not on a ball or robot in
  // front, behind which the outline may come nearer still ...
  for (int j = 1; j <= 2; ++j) {
    const int ui = p1 + j * step;
    if (ui < g.bbox[0] || ui > g.bbox[2]) break;
    const int vi = bottom_[static_cast<std::size_t>(ui)];
    if (vi >= 0 && ground_colour_below(ui, vi)) break;
    if (j == 2) return false;
  }
  // ... where the image cuts the goal's other end right past the post, the outline seen receding
  // before it (else the nearest part may lie beyond that edge) ...
  if (!fell && (u_end == 0 || u_end == width_ - 1) && std::abs(p1 - u_end) <= 2) return false;
  // ... and, where the image cuts the goal at that end, the column outwards shows no goal or the goal
  // meeting the carpet and receding (else the nearest part may lie beyond the image's edge).
  if (cut && bottom_[static_cast<std::size_t>(uo)] >= 0 &&
      (!contact_[static_cast<std::size_t>(uo)] || metric(static_cast<std::size_t>(uo)) >= best - std::max(params_.post_rise_px, 1.0)))
    return false;
  // Outwards of the post the ground goes on: the column there meets the carpet itself, where the
  // goal shows there and ends no lower than the post; or the carpet lies beside the post's base (one
  // row lower: beside a far post the carpet ends a pixel or so behind it, the floor beyond; the
  // goal's last column is often a mixed one, its lowest pixel above the carpet).
  const std::size_t ko = static_cast<std::size_t>(uo);
  const bool goal_out = uo >= g.bbox[0] && uo <= g.bbox[2] && bottom_[ko] >= 0;
  if (!(goal_out && contact_[ko] && bottom_[ko] <= vbase + 1) && !carpet_below(uo, vbase, camera)) return false;
  const double vb = vbase + 0.5;
  const double uc = 0.5 * (p0 + p1);
  // The base on the ground, and, where the post's top is in the image, the top at the goal's height.
  double gx, gy;
  if (!camera.ground_point(uc, vb, &gx, &gy)) return false;
  const double cxy[2] = {camera.T[0][3], camera.T[1][3]};
  double d = std::hypot(gx - cxy[0], gy - cxy[1]);
  double bearing[2] = {(gx - cxy[0]) / d, (gy - cxy[1]) / d};
  out->top_cue = false;
  const int um = static_cast<int>(std::floor(uc + 0.5));
  const std::size_t km = static_cast<std::size_t>(um);
  // The post rises above the camera (300 mm over at most 290): its colour crosses the horizon, or
  // leaves the image upwards.
  if (top_[km] < 0 || (top_[km] > 0 && camera.below_horizon(uc, top_[km] - 0.5) >= 0)) return false;
  if (top_ok_[km] && top_[km] >= 0) {
    const double us[2] = {uc, uc}, vs[2] = {vb, top_[km] - 0.5}, zs[2] = {0.0, params_.goal_height_mm};
    double d2, b2[2], rms;
    if (vertical_range(camera, us, vs, zs, 2, &d2, b2, &rms) && std::fabs(d2 - d) <= params_.cue_agreement * d) {
      d = d2;
      bearing[0] = b2[0];
      bearing[1] = b2[1];
      out->top_cue = true;
    }
  }
  out->ground[0] = cxy[0] + d * bearing[0];
  out->ground[1] = cxy[1] + d * bearing[1];
  out->distance = std::hypot(out->ground[0], out->ground[1]);
  if (out->distance > params_.max_range_mm) return false;
  // A post is as tall in the image as the goal's height at its range (coloured tape, a wall, a
  // blue robot's side are not): within post_height_ratio, or no taller where the image cuts its top.
  const double q0[3] = {out->ground[0], out->ground[1], 0.0}, q1[3] = {out->ground[0], out->ground[1], params_.goal_height_mm};
  double u0, v0, u1, v1;
  if (camera.project(q0, &u0, &v0) && camera.project(q1, &u1, &v1)) {
    const double want = std::hypot(u1 - u0, v1 - v0), seen = vb - (top_[km] - 0.5);
    if (seen > params_.post_height_ratio * want + 1.0) return false;
    if (top_ok_[km] && seen * params_.post_height_ratio + 1.0 < want) return false;
  }
  out->image[0] = uc;
  out->image[1] = vb;
  out->left = left;
  return true;
}

}  // namespace cmdash
