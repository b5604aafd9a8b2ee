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
  // Runs of one class; short unnamed (class 0) gaps inside a class are bridged.
  int nr = 0;
  for (int i = 0; i < n; ++i) {
    const int c = axis_[static_cast<std::size_t>(i)];
    if (nr > 0 && axis_runs_[static_cast<std::size_t>(nr - 1)].cls == c) {
      axis_runs_[static_cast<std::size_t>(nr - 1)].i1 = i;
      continue;
    }
    // Bridge: ... A, gap of 0s (<= axis_gap_px), A  ->  one run of A.
    if (nr >= 2 && axis_runs_[static_cast<std::size_t>(nr - 1)].cls == 0 && axis_runs_[static_cast<std::size_t>(nr - 2)].cls == c &&
        axis_runs_[static_cast<std::size_t>(nr - 1)].i1 - axis_runs_[static_cast<std::size_t>(nr - 1)].i0 + 1 <= params_.axis_gap_px) {
      --nr;
      axis_runs_[static_cast<std::size_t>(nr - 1)].i1 = i;
      continue;
    }
    axis_runs_[static_cast<std::size_t>(nr++)] = AxisRun{c, i, i};
  }
  // The bottom band's run directly below the top band's (at most band_gap_px unnamed between), nearest the middle.
  int kb = -1, kt = -1;
  double best = 1e30;
  for (int k = 0; k + 1 < nr; ++k) {
    const AxisRun& a = axis_runs_[static_cast<std::size_t>(k)];
    if (a.cls != bottom_cls) continue;
    int j = k + 1;
    if (axis_runs_[static_cast<std::size_t>(j)].cls == 0 && j + 1 < nr &&
        axis_runs_[static_cast<std::size_t>(j)].i1 - axis_runs_[static_cast<std::size_t>(j)].i0 + 1 <= params_.band_gap_px)
      ++j;
    if (axis_runs_[static_cast<std::size_t>(j)].cls != top_cls) continue;
    const double border = 0.5 * (a.i1 + axis_runs_[static_cast<std::size_t>(j)].i0);
    if (std::fabs(border - s0) < best) {
      best = std::fabs(border - s0);
      kb = k;
      kt = j;
    }
  }
  if (kb < 0) return false;
  const AxisRun& rb = axis_runs_[static_cast<std::size_t>(kb)];
  const AxisRun& rt = axis_runs_[static_cast<std::size_t>(kt)];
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
  // The next named run beyond `k` in direction `dir` (+1 up, -1 down), at most axis_gap_px unnamed between.
  auto next_run = [&](int k, int dir) -> int {
    int j = k + dir;
    if (j < 0 || j >= nr) return -1;
    if (axis_runs_[static_cast<std::size_t>(j)].cls == 0) {
      const AxisRun& g = axis_runs_[static_cast<std::size_t>(j)];
      if (g.i1 - g.i0 + 1 > params_.axis_gap_px) return -1;
      j += dir;
      if (j < 0 || j >= nr) return -1;
    }
    return j;
  };
  const int above = next_run(kt, +1);
  if (above >= 0 && axis_runs_[static_cast<std::size_t>(above)].cls >= 0)
    add(0.5 * (rt.i1 + axis_runs_[static_cast<std::size_t>(above)].i0), params_.beacon_height_mm);
  const int below = next_run(kb, -1);
  if (below >= 0 && axis_runs_[static_cast<std::size_t>(below)].cls == classes_.white) {
    const AxisRun& w = axis_runs_[static_cast<std::size_t>(below)];
    add(0.5 * (w.i1 + rb.i0), params_.beacon_base_mm);
    const int foot = next_run(below, -1);
    if (foot >= 0 && axis_runs_[static_cast<std::size_t>(foot)].cls == classes_.green)
      add(0.5 * (axis_runs_[static_cast<std::size_t>(foot)].i1 + w.i0), 0.0);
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
    double r[3];
    const double k[3] = {(us[0] - camera.cx) / camera.fx, (vs[0] - camera.cy) / camera.fy, 1.0};
    for (int i = 0; i < 3; ++i) r[i] = camera.T[i][0] * k[0] + camera.T[i][1] * k[1] + camera.T[i][2] * k[2];
    const double hr = std::hypot(r[0], r[1]);
    if (hr < 1e-9) return false;
    bearing[0] = r[0] / hr;
    bearing[1] = r[1] / hr;
    const double wpx = std::max(bbox_w(top), bbox_w(bottom));
    d = camera.fx * 2.0 * params_.beacon_radius_mm / wpx;
    // At that range the band border must show at its height (else the pair is no beacon).
    const double zb = camera.T[2][3] + d * r[2] / hr;
    if (std::fabs(zb - params_.beacon_border_mm) > 1.5 * d / camera.fy + 25.0) return false;
  }
  // The bands must be as wide as a beacon there (a wider pair is something else coloured so).
  const double want = camera.fx * 2.0 * params_.beacon_radius_mm / d;
  const double wpx = std::max(bbox_w(top), bbox_w(bottom));
  const bool cut = touches_border(top, width_, height_) || touches_border(bottom, width_, height_);
  if (wpx > params_.band_size_ratio * want + 1.0) return false;
  if (!cut && wpx * params_.band_size_ratio + 1.0 < want) return false;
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
