// Beacons: steps 1-4 of landmarks.h.
#include <algorithm>
#include <cmath>

#include "cmdash/landmarks.h"

namespace cmdash {

namespace {

int bbox_w(const Region& r) { return r.x1 - r.x0 + 1; }
int bbox_h(const Region& r) { return r.y1 - r.y0 + 1; }

// A region's extent (px) along the unit image direction (du, dv), from its box.
double extent_along(const Region& r, double du, double dv) {
  return bbox_w(r) * std::fabs(du) + bbox_h(r) * std::fabs(dv);
}

bool touches_border(const Region& r, int w, int h) { return r.x0 == 0 || r.y0 == 0 || r.x1 == w - 1 || r.y1 == h - 1; }

}  // namespace

void LandmarkDetector::find_beacons(const Segmenter& seg, const Camera& camera) {
  const int pink = classes_.pink;
  if (pink < 0 || pink > 255) return;
  const int goal_cls[2] = {classes_.yellow, classes_.skyblue};
  const int nmax = params_.max_band_regions;
  // Step 1: each pink region with its best stacked partner, best pairs first (a region is one band).
  struct Pair {
    int p, c, ccls;
    double score;
    bool c_on_top;
  };
  Pair pairs[16];
  int npairs = 0;
  int np = 0;
  for (int ip = seg.class_head(pink); ip >= 0 && np < nmax; ip = seg.region(ip).next, ++np) {
    const Region& P = seg.region(ip);
    if (P.area < params_.min_band_area) break;  // the list is sorted by area
    double eu, ev;
    image_up(camera, P.cx, P.cy, &eu, &ev);
    Pair best{-1, -1, -1, 1e30, false};
    for (int g = 0; g < 2; ++g) {
      const int cc = goal_cls[g];
      if (cc < 0 || cc > 255) continue;
      int nc = 0;
      for (int ic = seg.class_head(cc); ic >= 0 && nc < nmax; ic = seg.region(ic).next, ++nc) {
        const Region& C = seg.region(ic);
        if (C.area < params_.min_band_area) break;
        const double dx = C.cx - P.cx, dy = C.cy - P.cy;
        const double along = dx * eu + dy * ev;
        const double across = std::fabs(-dx * ev + dy * eu);
        const double half = 0.5 * (extent_along(P, eu, ev) + extent_along(C, eu, ev));
        const double wmax = std::max(bbox_w(P), bbox_w(C)), wmin = std::min(bbox_w(P), bbox_w(C));
        if (wmax > params_.band_width_ratio * wmin + 1.0) continue;
        if (across > 0.5 * wmax + 1.0) continue;
        const double gap = std::fabs(along) - half;
        if (gap > params_.band_gap_px + 1.0 || std::fabs(along) < 0.3 * half) continue;
        const double score = std::fabs(gap) + across;
        if (score < best.score) best = Pair{ip, ic, cc, score, along > 0};
      }
    }
    if (best.p < 0) continue;
    if (npairs < 16) {
      pairs[npairs++] = best;
    } else {
      ++dropped_;
    }
  }
  std::sort(pairs, pairs + npairs, [](const Pair& a, const Pair& b) { return a.score < b.score; });
  for (int k = 0; k < npairs; ++k) {
    const Pair& q = pairs[k];
    if (used(q.p) || used(q.c)) continue;
    const Region& P = seg.region(q.p);
    const Region& C = seg.region(q.c);
    BeaconPercept b;
    const bool ok = q.c_on_top ? measure_beacon(C, P, q.ccls, pink, camera, &b) : measure_beacon(P, C, pink, q.ccls, camera, &b);
    if (!ok) continue;
    const LandmarkColor goal = q.ccls == classes_.yellow ? LandmarkColor::Yellow : LandmarkColor::Skyblue;
    b.top = q.c_on_top ? goal : LandmarkColor::Pink;
    b.bottom = q.c_on_top ? LandmarkColor::Pink : goal;
    b.top_region = q.c_on_top ? q.c : q.p;
    b.bottom_region = q.c_on_top ? q.p : q.c;
    if (num_beacons_ >= static_cast<int>(beacons_.size())) {
      ++dropped_;
      continue;
    }
    beacons_[static_cast<std::size_t>(num_beacons_++)] = b;
    if (num_used_ + 2 <= static_cast<int>(used_.size())) {
      used_[static_cast<std::size_t>(num_used_++)] = q.p;
      used_[static_cast<std::size_t>(num_used_++)] = q.c;
    }
  }
}

// The runs of one class along the axis samples 0..n-1, a run of at most axis_gap_px samples of
// another class (inside the image) between two of the same class bridged; returns their number.
int LandmarkDetector::axis_runs(int n) {
  int nr = 0;
  for (int i = 0; i < n; ++i) {
    const int c = axis_[static_cast<std::size_t>(i)];
    AxisRun* last = nr > 0 ? &axis_runs_[static_cast<std::size_t>(nr - 1)] : nullptr;
    if (last != nullptr && last->cls == c) {
      last->i1 = i;
      continue;
    }
    if (nr >= 2 && c >= 0 && last->cls >= 0 && last->i1 - last->i0 + 1 <= params_.axis_gap_px &&
        axis_runs_[static_cast<std::size_t>(nr - 2)].cls == c) {
      --nr;
      axis_runs_[static_cast<std::size_t>(nr - 1)].i1 = i;
      continue;
    }
    axis_runs_[static_cast<std::size_t>(nr++)] = AxisRun{c, i, i};
  }
  return nr;
}

// Steps 2-4 for one pair: `top` above `bottom` in the image.
bool LandmarkDetector::measure_beacon(const Region& top, const Region& bottom, int top_cls, int bottom_cls,
                                      const Camera& camera, BeaconPercept* out) {
  const double cu = 0.5 * (top.cx + bottom.cx), cv = 0.5 * (top.cy + bottom.cy);
  double eu, ev;
  image_up(camera, cu, cv, &eu, &ev);
  // Sample the axis through the bands' middle, one pixel apart, index s0 at the middle, rising.
  const int n = static_cast<int>(axis_.size());
  const int s0 = n / 2;
  for (int i = 0; i < n; ++i) axis_[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(cls_at(cu + (i - s0) * eu, cv + (i - s0) * ev));
  // Runs of one class. Where two colours meet, the lens blur mixes them over a pixel or two, and a
  // mixed pixel takes whatever class lies between them in colour space (yellow and pink make orange,
  // sky-blue and pink white or blue), so a short run of any class inside a band is bridged.
  const int nr = axis_runs(n);
  auto run = [&](int k) -> const AxisRun& { return axis_runs_[static_cast<std::size_t>(k)]; };
  auto len = [&](int k) { return run(k).i1 - run(k).i0 + 1; };
  // From run k in direction dir (+1 up, -1 down), the first run of class `want` past at most `gap`
  // pixels of other classes inside the image (want < 0: the first run that is inside the image).
  auto next_run = [&](int k, int dir, int want, double gap) -> int {
    int skipped = 0;
    for (int j = k + dir; j >= 0 && j < nr; j += dir) {
      if (run(j).cls == -1) return -1;  // the image's edge
      if (want < 0 || run(j).cls == want) return j;
      skipped += len(j);
      if (skipped > gap) return -1;
    }
    return -1;
  };
  // The bottom band's run below the top band's (at most band_gap_px mixed pixels between), nearest the middle.
  int kb = -1, kt = -1;
  double best = 1e30;
  for (int k = 0; k + 1 < nr; ++k) {
    if (run(k).cls != bottom_cls) continue;
    const int j = next_run(k, +1, top_cls, params_.band_gap_px);
    if (j < 0) continue;
    const double border = 0.5 * (run(k).i1 + run(j).i0);
    if (std::fabs(border - s0) < best) {
      best = std::fabs(border - s0);
      kb = k;
      kt = j;
    }
  }
  if (kb < 0) return false;
  const AxisRun& rb = run(kb);
  const AxisRun& rt = run(kt);
  // The heights the image shows along the axis, each where two named colours meet.
  double us[4], vs[4], zs[4];
  int nc = 0;
  auto add = [&](double s, double z) {
    us[nc] = cu + (s - s0) * eu;
    vs[nc] = cv + (s - s0) * ev;
    zs[nc] = z;
    ++nc;
  };
  add(0.5 * (rb.i1 + rt.i0), params_.beacon_border_mm);
  // The top band's end: whatever follows it inside the image (not where the image cuts it).
  const int above = next_run(kt, +1, -1, 0);
  if (above >= 0 && (len(above) > params_.axis_gap_px || next_run(above, +1, -1, 0) >= 0))
    add(rt.i1 + 0.5, params_.beacon_height_mm);
  const int below = next_run(kb, -1, classes_.white, params_.axis_gap_px);
  if (below >= 0) {
    const AxisRun& w = run(below);
    add(0.5 * (w.i1 + rb.i0), params_.beacon_base_mm);
    const int foot = next_run(below, -1, classes_.green, params_.axis_gap_px);
    if (foot >= 0) add(0.5 * (run(foot).i1 + w.i0), 0.0);
  }
  // Step 3: the range of the beacon's surface.
  double d = 0, bearing[2] = {1, 0}, rms = 0;
  int cues = 0;
  if (nc >= 2 && vertical_range(camera, us, vs, zs, nc, &d, bearing, &rms)) {
    // One pixel's worth of height at that range, and a little: a cue further off is a wrong edge.
    const double tol = 1.5 * d / camera.fy + 10.0;
    if (rms > tol && nc >= 3) {
      // Refit without the worst cue.
      int worst = 0;
      double we = -1;
      for (int i = 0; i < nc; ++i) {
        double dd, bb[2], rr;
        double u2[4], v2[4], z2[4];
        int m = 0;
        for (int j = 0; j < nc; ++j)
          if (j != i) {
            u2[m] = us[j];
            v2[m] = vs[j];
            z2[m] = zs[j];
            ++m;
          }
        if (vertical_range(camera, u2, v2, z2, m, &dd, bb, &rr) && (we < 0 || rr < we)) {
          we = rr;
          worst = i;
        }
      }
      for (int j = worst; j + 1 < nc; ++j) {
        us[j] = us[j + 1];
        vs[j] = vs[j + 1];
        zs[j] = zs[j + 1];
      }
      --nc;
      if (!vertical_range(camera, us, vs, zs, nc, &d, bearing, &rms)) return false;
    }
    if (rms > 1.5 * d / camera.fy + 10.0) return false;
    cues = nc;
  } else {
    // The bands' width against the diameter (the wider band: the other may be partly hidden).
    double slope;
    if (!ray_bearing(camera, us[0], vs[0], bearing, &slope)) return false;
    const double wpx = std::max(bbox_w(top), bbox_w(bottom));
    d = camera.fx * 2.0 * params_.beacon_radius_mm / wpx;
    // At that range the band border must show at its height (else the pair is no beacon).
    const double zb = camera.T[2][3] + d * slope;
    if (std::fabs(zb - params_.beacon_border_mm) > 1.5 * d / camera.fy + 25.0) return false;
  }
  // The bands must be as wide as a beacon there (a wider pair is something else coloured so).
  const double want = camera.fx * 2.0 * params_.beacon_radius_mm / d;
  const double wpx = std::max(bbox_w(top), bbox_w(bottom));
  const bool cut = touches_border(top, width_, height_) || touches_border(bottom, width_, height_);
  if (wpx > params_.band_size_ratio * want + 1.0) return false;
  if (!cut && wpx * params_.band_size_ratio + 1.0 < want) return false;
  // A band cut by the image's left or right edge shows part of the beacon's width, and the axis
  // sampled through its middle is off the beacon's. The bands' other side is the silhouette's edge,
  // a ray tangent to the cylinder: the axis lies asin(R / D) in azimuth from it (D the axis's range),
  // towards the cut edge (image left is robot left). The range, from heights along a vertical of the
  // surface, barely changes.
  const int bx0 = std::min(top.x0, bottom.x0), bx1 = std::max(top.x1, bottom.x1);
  if ((bx0 == 0) != (bx1 == width_ - 1)) {
    double edge[2], slope;
    if (!ray_bearing(camera, bx0 == 0 ? bx1 + 0.5 : bx0 - 0.5, vs[0], edge, &slope)) return false;
    const double a = std::asin(std::min(1.0, params_.beacon_radius_mm / (d + params_.beacon_radius_mm))) * (bx0 == 0 ? 1 : -1);
    bearing[0] = edge[0] * std::cos(a) - edge[1] * std::sin(a);
    bearing[1] = edge[0] * std::sin(a) + edge[1] * std::cos(a);
  }
  // Step 4: the axis lies one radius behind the surface.
  const double D = d + params_.beacon_radius_mm;
  out->ground[0] = camera.T[0][3] + D * bearing[0];
  out->ground[1] = camera.T[1][3] + D * bearing[1];
  out->distance = std::hypot(out->ground[0], out->ground[1]);
  if (out->distance > params_.max_range_mm) return false;
  const double p[3] = {out->ground[0], out->ground[1], params_.beacon_border_mm};
  if (!camera.project(p, &out->image[0], &out->image[1])) return false;
  out->cues = cues;
  out->residual_mm = rms;
  return true;
}

}  // namespace cmdash
