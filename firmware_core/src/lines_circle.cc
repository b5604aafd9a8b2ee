// Step 9: the centre circle and the ring pieces it explains (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

namespace {

// The pixel quantisation (+-0.5 px) as a ground distance (mm) along the unit ground direction (rx, ry) at
// ground point (px, py): depth and lateral scales of a camera at ground position (ox, oy), height h.
double ground_sigma(double px, double py, double rx, double ry, double ox, double oy, double h, double f) {
  const double vx = px - ox, vy = py - oy;
  const double rho2 = vx * vx + vy * vy, rho = std::sqrt(std::max(rho2, 1.0));
  const double along = (rx * vx + ry * vy) / rho;
  const double sd = 0.5 * (rho2 + h * h) / (f * std::max(h, 1.0));
  const double sl = 0.5 * std::sqrt(rho2 + h * h) / f;
  return std::sqrt(along * along * sd * sd + (1 - along * along) * sl * sl + 25.0);
}

}  // namespace
int LineDetector::circle_evidence(const Camera& cam, double cx, double cy, double heading, bool split,
                                  int counts[2][6], int* in_view) const {
  // counts[half]: [0] ring samples seen (in the image, at least min_ring_px wide, not hidden by
  // another object), [1] white ones, [2] judged inside, [3] green inside, [4] judged outside,
  // [5] green outside. A robot or the ball in front of the ring hides a sample: it is neither for nor
  // against. Without `split` everything goes to half 0. `in_view`: samples in the image at least half
  // a pixel wide (the data contract's "visible").
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm;
  for (int s = 0; s < 2; ++s)
    for (int k = 0; k < 6; ++k) counts[s][k] = 0;
  int total = 0, view = 0;
  const int K = 72;
  for (int k = 0; k < K; ++k) {
    const double phi = 2 * kPi * k / K, cs = std::cos(phi), sn = std::sin(phi);
    double u, v, ui, vi, uo, vo;
    if (!project_ground(cam, cx + R * cs, cy + R * sn, &u, &v)) continue;
    if (!project_ground(cam, cx + (R - hw) * cs, cy + (R - hw) * sn, &ui, &vi)) continue;
    if (!project_ground(cam, cx + (R + hw) * cs, cy + (R + hw) * sn, &uo, &vo)) continue;
    if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) continue;
    const std::uint8_t c0 = code_at(u, v);
    if (c0 == kVoid) continue;
    double ex = uo - ui, ey = vo - vi;
    const double w = len2(ex, ey);
    if (c0 == kOther) continue;  // hidden by a robot or the ball
    if (w >= 0.5) ++view;
    if (w < p_.circle_min_ring_px) continue;
    if (u < 0.5 || v < 0.5 || u > width_ - 1.5 || v > height_ - 1.5) continue;
    ex /= w;
    ey /= w;
    const int half = split ? (std::sin(phi - heading) >= 0 ? 0 : 1) : 0;
    int* cnt = counts[half];
    ++cnt[0];
    ++total;
    bool white = false;
    for (const double o : {0.0, -0.5, 0.5}) white = white || code_at(u + o * ex, v + o * ey) == kWhite;
    if (white) ++cnt[1];
    const std::uint8_t ci = code_at(ui - 1.5 * ex, vi - 1.5 * ey), co = code_at(uo + 1.5 * ex, vo + 1.5 * ey);
    if (ci != kOther && ci != kVoid) {
      ++cnt[2];
      cnt[3] += ci == kGreen;
    }
    if (co != kOther && co != kVoid) {
      ++cnt[4];
      cnt[5] += co == kGreen;
    }
  }
  if (in_view) *in_view = view;
  return total;
}

bool LineDetector::refine_circle(const Camera& cam, double* cx, double* cy) const {
  // Known radii: inner borders (green towards the centre) at R - w/2, outer ones at R + w/2. Weighted
  // Gauss-Newton on the ground, each point weighted by its pixel quantisation seen on the ground.
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm;
  (void)cam;
  for (int it = 0; it < 4; ++it) {
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    int used = 0;
    for (int q = 0; q < n_pieces_; ++q) {
      const Piece& pc = pieces_[q];
      if (pc.kind == 2 || pc.contour < 0 || !pnorm_ok_[q]) continue;
      // Skip pieces whose ground extent cannot reach the ring.
      const float* bb = &pbox_[3 * q];
      const double dc = len2(bb[0] - *cx, bb[1] - *cy);
      if (dc + bb[2] < R - hw - 120 || dc - bb[2] > R + hw + 120) continue;
      const Contour& C = contours_[pc.contour];
      const double gnx = pnorm_[2 * q], gny = pnorm_[2 * q + 1];
      for (int k = pc.i0; k < pc.i1; ++k) {
        const int idx = C.begin + wrap_index(k, C.n);
        const float px = gpt_[2 * idx], py = gpt_[2 * idx + 1];
        if (!(px == px)) continue;  // NaN: not on the ground
        double rx = px - *cx, ry = py - *cy;
        const double d = len2(rx, ry);
        if (d < 1e-6) continue;
        rx /= d;
        ry /= d;
        const double side = gnx * rx + gny * ry;
        if (std::fabs(side) < 0.5) continue;
        const double e = d - (side < 0 ? R - hw : R + hw);
        const float* g = &gsc_[4 * idx];
        const double along = rx * g[0] + ry * g[1];
        const double s2 = along * along * g[2] + (1 - along * along) * g[3] + 25.0;
        if (e * e > (it == 0 ? 9 * s2 + 3600.0 : 9 * s2 + 400.0)) continue;
        const double w = 1.0 / s2;
        a11 += w * rx * rx;
        a12 += w * rx * ry;
        a22 += w * ry * ry;
        b1 += w * e * rx;
        b2 += w * e * ry;
        ++used;
      }
    }
    if (used < 8) return false;
    const double det = a11 * a22 - a12 * a12;
    if (det <= 1e-12 * (a11 + a22) * (a11 + a22)) return false;  // the points constrain one direction only
    const double dx = (a22 * b1 - a12 * b2) / det, dy = (a11 * b2 - a12 * b1) / det;
    *cx += dx;
    *cy += dy;
    if (len2(dx, dy) < 0.5) break;
  }
  return true;
}

void LineDetector::find_circle(const Camera& cam) {
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm, Rin = R - hw;
  // 1. Hypotheses for the centre (ground, robot frame): from two half-disc triangles (the report's
  // construction: each half-disc's boundary gives its two ends on the halfway line and its apex), and
  // from every arc alone (its border's known radius from its middle towards its fitted centre).
  constexpr int kMaxHyp = 16;
  double hx[kMaxHyp], hy[kMaxHyp];
  int nh = 0;
  auto add_hyp = [&](double x, double y) {
    for (int k = 0; k < nh; ++k)
      if (len2(hx[k] - x, hy[k] - y) < 40.0) return;
    if (nh < kMaxHyp) {
      hx[nh] = x;
      hy[nh] = y;
      ++nh;
    }
  };
  for (int a = 0; a < n_arcs_; ++a) {
    const Arc& A = arcs_[a];
    if (!A.inner || !A.closed_ends) continue;
    for (int b = a + 1; b < n_arcs_; ++b) {
      const Arc& B = arcs_[b];
      if (!B.inner || !B.closed_ends) continue;
      ++stats_.triangles;
      auto tri = [&](const Arc& T, double* ux, double* uy, double* L, double* h, double* apex_angle) {
        double dx = T.e2[0] - T.e1[0], dy = T.e2[1] - T.e1[1];
        *L = len2(dx, dy);
        if (*L < 1e-9) return false;
        *ux = dx / *L;
        *uy = dy / *L;
        *h = (T.apex[0] - T.e1[0]) * -*uy + (T.apex[1] - T.e1[1]) * *ux;  // signed apex height
        const double p1x = T.e1[0] - T.apex[0], p1y = T.e1[1] - T.apex[1];
        const double p2x = T.e2[0] - T.apex[0], p2y = T.e2[1] - T.apex[1];
        *apex_angle = std::fabs(angle_between(p1x, p1y, p2x, p2y));
        return true;
      };
      double ax, ay, La, ha, aa, bx, by, Lb, hb, ab;
      if (!tri(A, &ax, &ay, &La, &ha, &aa) || !tri(B, &bx, &by, &Lb, &hb, &ab)) continue;
      if (std::fabs(ax * by - ay * bx) > std::sin(15 * kDeg)) continue;  // parallel sides
      const double Lexp = 2 * std::sqrt(std::max(Rin * Rin - hw * hw, 1.0));
      bool shape = true;
      for (const double L : {La, Lb}) shape = shape && L > 0.6 * Lexp && L < 1.4 * Lexp;
      for (const double h : {std::fabs(ha), std::fabs(hb)}) shape = shape && h > 0.55 * (Rin - hw) && h < 1.5 * Rin;
      for (const double g : {aa, ab}) shape = shape && g > 60 * kDeg && g < 130 * kDeg;
      if (!shape || std::fabs(aa - ab) > 30 * kDeg) continue;  // consistent angles
      const double mbx = 0.5 * (B.e1[0] + B.e2[0]), mby = 0.5 * (B.e1[1] + B.e2[1]);
      const double max_ = 0.5 * (A.e1[0] + A.e2[0]), may = 0.5 * (A.e1[1] + A.e2[1]);
      const double nax = -ay, nay = ax, sa = ha > 0 ? 1 : -1;
      const double off = ((mbx - max_) * nax + (mby - may) * nay) * sa;  // close sides, apexes apart
      if (off > 0.5 * hw || off < -(2 * p_.line_width_mm + 40)) continue;
      const double apb = ((B.apex[0] - max_) * nax + (B.apex[1] - may) * nay) * sa;
      if (apb > -0.5 * Rin) continue;
      const double cax = max_ - sa * nax * hw, cay = may - sa * nay * hw;
      const double cbx = mbx + sa * nax * hw, cby = mby + sa * nay * hw;
      if (len2(cax - cbx, cay - cby) > p_.circle_max_center_disagreement_mm) continue;
      add_hyp(0.5 * (cax + cbx), 0.5 * (cay + cby));
    }
  }
  for (int a = 0; a < n_arcs_; ++a) {
    const Arc& A = arcs_[a];
    const Contour& C = contours_[A.contour];
    const Point& M = pt(C, (A.i0 + A.i1) / 2);
    double mx, my;
    if (!ground(cam, 0.5 * M.x2, 0.5 * M.y2, &mx, &my)) continue;
    double ux = A.gx - mx, uy = A.gy - my;
    const double ul = len2(ux, uy);
    if (ul < 1e-6) continue;
    const double rb = A.inner ? R - hw : R + hw;
    add_hyp(mx + ux / ul * rb, my + uy / ul * rb);
  }
  // ...and from every line short enough on the ground to be a flattened piece of the ring (far away
  // the ring's halves look straight and no arc is traced): the centre a radius to either side of it.
  for (int i = 0; i < n_lines_; ++i) {
    const LinePercept& L = lines_[i];
    if (!L.has_robot) continue;
    const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
    const double gl = len2(dx, dy);
    if (gl < 1e-6 || gl > 2 * (R + hw)) continue;
    const double mx = 0.5 * (L.robot[0][0] + L.robot[1][0]), my = 0.5 * (L.robot[0][1] + L.robot[1][1]);
    for (const double sd : {1.0, -1.0}) {
      const double ox = mx - sd * dy / gl * R, oy = my + sd * dx / gl * R;
      // A quick look first (the full check is costly): the rest of such a ring, away from the line,
      // shows white where it is in view.
      const double a0 = std::atan2(my - oy, mx - ox);
      int seen = 0, in_view = 0;
      for (int k = 2; k <= 10; ++k) {
        const double a = a0 + k * (kPi / 6);
        double u, v;
        if (!project_ground(cam, ox + R * std::cos(a), oy + R * std::sin(a), &u, &v) || u < 1 || v < 1 ||
            u > width_ - 2 || v > height_ - 2)
          continue;
        ++in_view;
        bool w = ridge_near(u, v);
        for (int yy = -1; yy <= 1 && !w; ++yy)
          for (int xx = -1; xx <= 1 && !w; ++xx) w = code_at(u + xx, v + yy) == kWhite;
        seen += w;
      }
      if (in_view >= 3 && 2 * seen >= in_view) add_hyp(ox, oy);
    }
  }
  stats_.circle_hypotheses = nh;
  if (nh == 0) return;
  stats_.circle_stage = 1;
  // 2. Ground points of the contours and ground outward normals of the pieces, once.
  const float nan = std::nanf("");
  for (int c = 0; c < n_contours_; ++c) {
    const Contour& C = contours_[c];
    for (int k = 0; k < C.n; ++k) {
      const Point& P = points_[C.begin + k];
      double x, y;
      const bool ok = ground(cam, 0.5 * P.x2, 0.5 * P.y2, &x, &y) && x * x + y * y < p_.max_range_mm * p_.max_range_mm;
      gpt_[2 * (C.begin + k)] = ok ? static_cast<float>(x) : nan;
      gpt_[2 * (C.begin + k) + 1] = ok ? static_cast<float>(y) : nan;
      if (ok) {
        // The pixel quantisation on the ground at this point: squared depth and lateral scales (mm)
        // and the depth direction, for weighting the circle fit (see ground_sigma).
        const double vx = x - cam.T[0][3], vy = y - cam.T[1][3], h = std::max(cam.T[2][3], 1.0);
        const double rho2 = vx * vx + vy * vy, rho = std::sqrt(std::max(rho2, 1.0));
        const double sd = 0.5 * (rho2 + h * h) / (cam.fy * h), sl = 0.5 * std::sqrt(rho2 + h * h) / cam.fy;
        float* g = &gsc_[4 * (C.begin + k)];
        g[0] = static_cast<float>(vx / rho);
        g[1] = static_cast<float>(vy / rho);
        g[2] = static_cast<float>(sd * sd);
        g[3] = static_cast<float>(sl * sl);
      }
    }
  }
  for (int q = 0; q < n_pieces_; ++q) {
    Piece& pc = pieces_[q];
    pnorm_ok_[q] = 0;
    if (pc.kind == 2 || pc.contour < 0) continue;
    double g0x, g0y, g1x, g1y;
    if (!ground(cam, pc.cx, pc.cy, &g0x, &g0y) || !ground(cam, pc.cx + pc.nx, pc.cy + pc.ny, &g1x, &g1y)) continue;
    const double l = len2(g1x - g0x, g1y - g0y);
    if (l < 1e-9 || g0x * g0x + g0y * g0y > p_.max_range_mm * p_.max_range_mm) continue;
    pnorm_[2 * q] = static_cast<float>((g1x - g0x) / l);
    pnorm_[2 * q + 1] = static_cast<float>((g1y - g0y) / l);
    pnorm_ok_[q] = 1;
  }
  for (int q = 0; q < n_pieces_; ++q) {
    // Each piece's ground extent: centre and radius of a circle holding its points.
    if (!pnorm_ok_[q]) continue;
    const Piece& pc = pieces_[q];
    const Contour& C = contours_[pc.contour];
    double sx = 0, sy = 0;
    int n = 0;
    for (int k = pc.i0; k <= pc.i1; ++k) {
      const int idx = C.begin + wrap_index(k, C.n);
      const float px = gpt_[2 * idx], py = gpt_[2 * idx + 1];
      if (!(px == px)) continue;
      sx += px;
      sy += py;
      ++n;
    }
    if (n == 0) {
      pnorm_ok_[q] = 0;
      continue;
    }
    sx /= n;
    sy /= n;
    double r = 0;
    for (int k = pc.i0; k <= pc.i1; ++k) {
      const int idx = C.begin + wrap_index(k, C.n);
      const float px = gpt_[2 * idx], py = gpt_[2 * idx + 1];
      if (!(px == px)) continue;
      r = std::max(r, len2(px - sx, py - sy));
    }
    pbox_[3 * q] = static_cast<float>(sx);
    pbox_[3 * q + 1] = static_cast<float>(sy);
    pbox_[3 * q + 2] = static_cast<float>(r);
  }
  // 3. Refine each hypothesis, then check the whole ring through the camera: white along it where the
  // line is at least a pixel wide, green on both sides.
  double best = -1, bx = 0, by = 0;
  double rx[kMaxHyp], ry[kMaxHyp];
  int nr = 0;
  for (int k = 0; k < nh; ++k) {
    // Hypotheses from the same circle converge to one centre: refine and check each centre once.
    bool seen = false;
    for (int q = 0; q < nr && !seen; ++q) seen = len2(rx[q] - hx[k], ry[q] - hy[k]) < 50.0;
    if (seen) continue;
    double cx = hx[k], cy = hy[k];
    if (!refine_circle(cam, &cx, &cy)) continue;
    for (int q = 0; q < nr && !seen; ++q) seen = len2(rx[q] - cx, ry[q] - cy) < 20.0;
    rx[nr] = cx;
    ry[nr] = cy;
    ++nr;
    if (seen) continue;
    int cnt[2][6], view = 0;
    const int n = circle_evidence(cam, cx, cy, 0, false, cnt, &view);
    const double white = static_cast<double>(cnt[0][1]) / std::max(n, 1),
                 gin = static_cast<double>(cnt[0][3]) / std::max(cnt[0][2], 1),
                 gout = static_cast<double>(cnt[0][5]) / std::max(cnt[0][4], 1);
    // Reported only when at least 40% of the ring is in view (the data contract's rule for the truth).
    if (view < 0.4 * 72) continue;
    const float nf = static_cast<float>(n);
    if (nf > stats_.circle_best[0] || (nf == stats_.circle_best[0] && white > stats_.circle_best[1])) {
      stats_.circle_best[0] = static_cast<float>(n);
      stats_.circle_best[1] = static_cast<float>(white);
      stats_.circle_best[2] = static_cast<float>(gin);
      stats_.circle_best[3] = static_cast<float>(gout);
    }
    if (n < 12) continue;
    if (white < p_.circle_min_white || gin < 0.6 || gout < 0.6 || cnt[0][2] < 8 || cnt[0][4] < 8) continue;
    const double score = white + 0.5 * (gin + gout);
    if (score > best) {
      best = score;
      bx = cx;
      by = cy;
    }
  }
  if (best < 0) return;
  stats_.circle_stage = 2;
  // 4. The halfway line through the centre: a detected line passing through it, else the diameter that
  // is white where it can be seen.
  double heading = 0;
  bool have_heading = false;
  double best_d = 1e18;
  for (int i = 0; i < n_lines_; ++i) {
    const LinePercept& L = lines_[i];
    if (!L.has_robot) continue;
    const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
    const double l = len2(dx, dy);
    if (l < 1e-6) continue;
    const double t = ((bx - L.robot[0][0]) * dx + (by - L.robot[0][1]) * dy) / (l * l);
    if (t * l < -R || t * l > l + R) continue;
    const double d = std::fabs((bx - L.robot[0][0]) * dy - (by - L.robot[0][1]) * dx) / l;
    const double tol = 30.0 + 2 * ground_sigma(bx, by, -dy / l, dx / l, cam.T[0][3], cam.T[1][3], cam.T[2][3], cam.fy);
    if (d < tol && d < best_d) {
      best_d = d;
      heading = std::atan2(dy, dx);
      have_heading = true;
    }
  }
  if (have_heading) {
    // The centre lies on the halfway line: keep the ring's estimate along it, the line's across it.
    const double ux = std::cos(heading), uy = std::sin(heading);
    for (int i = 0; i < n_lines_; ++i) {
      const LinePercept& L = lines_[i];
      if (!L.has_robot) continue;
      const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
      const double l = len2(dx, dy);
      if (l < 1e-6 || std::fabs(std::atan2(dy, dx) - heading) > 1e-9) continue;
      const double d = ((bx - L.robot[0][0]) * -uy + (by - L.robot[0][1]) * ux);
      bx -= d * -uy;
      by -= d * ux;
      break;
    }
  } else {
    int best_hits = -1;
    for (int k = 0; k < 90; ++k) {
      const double th = kPi * k / 90, ux = std::cos(th), uy = std::sin(th);
      int res = 0, hits = 0;
      for (int j = -7; j <= 7; ++j) {
        if (j == 0) continue;
        const double r = (Rin - hw) * j / 7.5;
        double u, v, u1, v1, u2, v2;
        const double gx = bx + r * ux, gy = by + r * uy;
        if (!project_ground(cam, gx, gy, &u, &v) || !project_ground(cam, gx - hw * uy, gy + hw * ux, &u1, &v1) ||
            !project_ground(cam, gx + hw * uy, gy - hw * ux, &u2, &v2))
          continue;
        if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1 || len2(u2 - u1, v2 - v1) < 1.0) continue;
        ++res;
        if (code_at(u, v) == kWhite) ++hits;
      }
      if (res >= 4 && hits >= 0.6 * res && hits > best_hits) {
        best_hits = hits;
        heading = th;
        have_heading = true;
      }
    }
  }
  if (!have_heading) return;
  stats_.circle_stage = 3;
  // 5. The two halves (the report's two triangles: the points where the halfway line meets the circle
  // and the arc's apex). A half in view must show its arc (white where resolvable) and green inside,
  // and its triangle's vertices must be white wherever they can be seen; at least one half must be
  // seen whole that way. A half out of view (a close circle fills the image) is not held against it.
  int cnt[2][6];
  circle_evidence(cam, bx, by, heading, true, cnt, nullptr);
  const double ux = std::cos(heading), uy = std::sin(heading), nx = -uy, ny = ux;
  int verified = 0;
  for (int s = 0; s < 2; ++s) {
    const bool arc_seen = cnt[s][0] >= 3;
    if (arc_seen && cnt[s][1] < 0.5 * cnt[s][0]) return;
    const double sg = s == 0 ? 1 : -1;
    int tot = 0, g = 0;
    for (const double along : {-0.5, 0.0, 0.5})
      for (const double out : {0.25, 0.5, 0.75}) {
        double u, v;
        if (!project_ground(cam, bx + ux * along * Rin + sg * nx * out * Rin, by + uy * along * Rin + sg * ny * out * Rin,
                            &u, &v))
          continue;
        if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) continue;
        const std::uint8_t c = code_at(u, v);
        if (c == kVoid || c == kOther) continue;  // out of view, or hidden by a robot or the ball
        ++tot;
        if (c == kGreen) ++g;
      }
    if (tot >= 3 && g < p_.circle_min_green_fraction * tot) return;
    if (arc_seen && tot >= 3) ++verified;
  }
  if (verified == 0) return;
  stats_.circle_stage = 4;
  const double dirs[4][2] = {{ux, uy}, {-ux, -uy}, {nx, ny}, {-nx, -ny}};
  int vseen = 0, vwhite = 0;
  for (const auto& d : dirs) {
    double u, v, u1, v1, u2, v2;
    const double gx = bx + R * d[0], gy = by + R * d[1];
    if (!project_ground(cam, gx, gy, &u, &v) || !project_ground(cam, gx - hw * d[0], gy - hw * d[1], &u1, &v1) ||
        !project_ground(cam, gx + hw * d[0], gy + hw * d[1], &u2, &v2))
      continue;
    const double wv = len2(u2 - u1, v2 - v1);
    if (u < 1 || v < 1 || u > width_ - 2 || v > height_ - 2 || wv < 1.5) continue;
    const std::uint8_t c0 = code_at(u, v);
    if (c0 == kOther) continue;  // hidden
    bool white = false;
    const int rad = wv > 3 ? 1 : 2;  // a thin ring's vertex may sit a pixel or two from its pixels
    for (int dy = -rad; dy <= rad && !white; ++dy)
      for (int dx = -rad; dx <= rad && !white; ++dx) white = code_at(u + dx, v + dy) == kWhite;
    ++vseen;
    vwhite += white;
  }
  if (2 * vwhite < vseen) return;
  double u, v;
  if (!project_ground(cam, bx, by, &u, &v)) return;
  circle_.found = true;
  stats_.circle_stage = 5;
  circle_.image[0] = static_cast<float>(u);
  circle_.image[1] = static_cast<float>(v);
  circle_.robot[0] = static_cast<float>(bx);
  circle_.robot[1] = static_cast<float>(by);
  heading = std::fmod(heading, kPi);
  if (heading < 0) heading += kPi;
  circle_.heading = static_cast<float>(heading);
  circle_.radius_mm = static_cast<float>(R);
  // Lines along the ring are pieces of the circle, not field lines.
  int keep = 0;
  for (int i = 0; i < n_lines_; ++i) {
    const LinePercept& L = lines_[i];
    bool ring = false;
    if (L.has_robot) {
      // Both ends and the middle on the ring (a chord through the centre, the halfway line, is kept).
      ring = true;
      for (int e = 0; e < 3; ++e) {
        const double px = e < 2 ? L.robot[e][0] : 0.5 * (L.robot[0][0] + L.robot[1][0]);
        const double py = e < 2 ? L.robot[e][1] : 0.5 * (L.robot[0][1] + L.robot[1][1]);
        const double d = len2(px - bx, py - by);
        const double sgm = ground_sigma(px, py, (px - bx) / std::max(d, 1.0), (py - by) / std::max(d, 1.0),
                                        cam.T[0][3], cam.T[1][3], cam.T[2][3], cam.fy);
        ring = ring && std::fabs(d - R) < 3 * sgm + 30.0;
      }
      if (!ring) {
        // A piece of the ring merged with something collinear beyond it (far away the ring looks flat):
        // much of its length on the ring, where a line through the circle only crosses it.
        int on = 0;
        const int ns = 16;
        for (int k = 0; k < ns; ++k) {
          const double f = (k + 0.5) / ns;
          const double px = L.robot[0][0] + f * (L.robot[1][0] - L.robot[0][0]);
          const double py = L.robot[0][1] + f * (L.robot[1][1] - L.robot[0][1]);
          const double d = len2(px - bx, py - by);
          const double sgm = ground_sigma(px, py, (px - bx) / std::max(d, 1.0), (py - by) / std::max(d, 1.0),
                                          cam.T[0][3], cam.T[1][3], cam.T[2][3], cam.fy);
          on += std::fabs(d - R) < sgm + 0.5 * p_.line_width_mm;
        }
        // A line through the centre is the halfway line; any other line on the ring for a few of its
        // samples is a ring piece merged with a line beyond it (no other field line comes near the ring).
        const double gdx = L.robot[1][0] - L.robot[0][0], gdy = L.robot[1][1] - L.robot[0][1];
        const double gl = std::max(len2(gdx, gdy), 1e-9);
        const double off = std::fabs((bx - L.robot[0][0]) * gdy - (by - L.robot[0][1]) * gdx) / gl;
        ring = on >= ns / 2 || (off > 0.5 * R && on >= 3);
      }
    }
    if (!ring) {
      lid_[keep] = lid_[i];
      lparent_[keep] = lparent_[i];
      lines_[keep++] = L;
    }
  }
  n_lines_ = keep;
}

bool LineDetector::ring_piece(const Camera& cam, const LinePercept& L) const {
  // A flat-looking piece of a centre circle the circle stage did not find: the rest of the ring is in
  // view where a circle of the ring's radius touching the line at its middle would run. A straight field
  // line has carpet there (the halfway line crosses the ring at two points only).
  if (!L.has_robot || p_.ring_check_min_white <= 0) return false;
  const double mx = 0.5 * (L.robot[0][0] + L.robot[1][0]), my = 0.5 * (L.robot[0][1] + L.robot[1][1]);
  const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
  const double gl = len2(dx, dy);
  if (gl < 1e-6) return false;
  const double tx = dx / gl, ty = dy / gl;
  const double R = p_.circle_radius_mm;
  // Much longer on the ground than the ring is wide, it is no piece of it (twice: far lines' ends are
  // uncertain in depth, and a ring piece may have merged with something collinear).
  if (gl > 4 * (R + 0.5 * p_.line_width_mm)) return false;
  constexpr int kSamples = 36;
  struct Dirs {
    double c[kSamples], s[kSamples];
    Dirs() {
      for (int k = 0; k < kSamples; ++k) {
        c[k] = std::cos((k + 0.5) * 2 * kPi / kSamples);
        s[k] = std::sin((k + 0.5) * 2 * kPi / kSamples);
      }
    }
  };
  static const Dirs dirs;  // sample directions relative to the tangent point's
  const int kMaxJudged = kSamples - 2 * (70 * kSamples / 360);  // samples away from the line
  const double kRingClear = 0.5 * p_.line_width_mm + 50.0;  // mm from the ring's middle: carpet
  for (const double sd : {1.0, -1.0}) {
    // The line's middle is the ring's apex only up to the chord's sagitta: a few centre distances.
    for (const double dr : {0.0, -0.15, 0.15, -0.3}) {
      const double d = R * (1.0 + dr);
      const double cx = mx - sd * ty * d, cy = my + sd * tx * d;  // centre on the sd side of the line
      const double c0 = (mx - cx) / d, s0 = (my - cy) / d;  // towards the tangent point
      int judged = 0, white = 0;
      for (int k = 0; k < kSamples; ++k) {
        if (dirs.c[k] > std::cos(70 * kDeg)) continue;  // along the line itself
        double u, v;
        const double ca = c0 * dirs.c[k] - s0 * dirs.s[k], sa = s0 * dirs.c[k] + c0 * dirs.s[k];
        if (!project_ground(cam, cx + R * ca, cy + R * sa, &u, &v)) continue;
        if (u < 1 || v < 1 || u > width_ - 2 || v > height_ - 2) continue;
        const std::uint8_t c = code_at(u, v);
        if (c == kVoid || c == kOther) continue;
        bool w = ridge_near(u, v);
        for (int yy = -1; yy <= 1 && !w; ++yy)
          for (int xx = -1; xx <= 1 && !w; ++xx) w = code_at(u + xx, v + yy) == kWhite;
        if (w) {
          if (on_other_line(L, u, v)) continue;  // white explained by another line
          // The ring is a band of paint with carpet on both sides (not the white beyond the field's edge).
          double ui, vi, uo, vo;
          w = project_ground(cam, cx + (R - kRingClear) * ca, cy + (R - kRingClear) * sa, &ui, &vi) &&
              project_ground(cam, cx + (R + kRingClear) * ca, cy + (R + kRingClear) * sa, &uo, &vo);
          if (w) {
            const std::uint8_t ci = code_at(ui, vi), co = code_at(uo, vo);
            w = (ci == kGreen || ci == kUnknown) && (co == kGreen || co == kUnknown);
          }
        }
        ++judged;
        white += w;
        // Too many carpet samples already: this circle is not the ring.
        if (judged - white > (1.0 - p_.ring_check_min_white) * kMaxJudged) break;
      }
      if (judged >= p_.ring_check_min_samples && white >= p_.ring_check_min_white * judged) return true;
    }
  }
  return false;
}

bool LineDetector::curved_on_ground(const Camera& cam, const LinePercept& L) const {
  // A near piece of the centre circle's ring can look straight in the image for 20-40 px, but on the
  // ground its middle bends by the ring's sagitta (chord^2 / 8R, 15 mm over 150 mm), many times what the
  // pixels resolve there. The white band's middle is measured across the line at 11 points (its two
  // edges, the band as wide as the line: not at a crossing), put on the ground, and fitted with a
  // parabola along the chord (at least 5 points measured): when the ring's sagitta is at least 3 times
  // the ground noise and the fitted bend at least half of it, the line is a piece of the ring.
  if (p_.ring_bend_check == 0 || !L.has_robot || L.expected_width_px < 1.0) return false;
  const double u0 = L.image[0][0], v0 = L.image[0][1];
  const double du = L.image[1][0] - u0, dv = L.image[1][1] - v0;
  const double len = len2(du, dv);
  if (len < p_.min_line_px) return false;
  const double tu = du / len, tv = dv / len, nu = -tv, nv = tu;
  const double w = L.expected_width_px;
  constexpr int kN = 11;
  double gx[kN], gy[kN];
  int n = 0;
  for (int k = 0; k < kN; ++k) {
    const double s = (k + 0.5) * len / kN;
    const double pu = u0 + s * tu, pv = v0 + s * tv;
    double wk;
    if (code_at(pu, pv) != kWhite || !projected_line_width(cam, pu, pv, tu, tv, p_.line_width_mm, &wk)) continue;
    double e[2];
    bool ok = true;
    for (int side = 0; side < 2 && ok; ++side) {
      const double sg = side == 0 ? 1.0 : -1.0;
      double o = 0.5;
      while (o < 1.5 * wk + 3 && code_at(pu + sg * o * nu, pv + sg * o * nv) == kWhite) o += 0.5;
      const std::uint8_t c = code_at(pu + sg * o * nu, pv + sg * o * nv);
      ok = c == kGreen || c == kUnknown;
      e[side] = o - 0.25;
    }
    // The band as wide as the line projected there (within a pixel and a quarter): not where another
    // line joins it, nor where its edge is broken.
    if (!ok || std::fabs(e[0] + e[1] - wk) > std::max(1.0, 0.25 * wk)) continue;
    const double c = 0.5 * (e[0] - e[1]);
    if (!ground(cam, pu + c * nu, pv + c * nv, &gx[n], &gy[n])) continue;
    ++n;
  }
  if (n < 5) return false;
  const double cx = gx[n - 1] - gx[0], cy = gy[n - 1] - gy[0];
  const double lg = len2(cx, cy);
  if (lg < 1e-6) return false;
  // Along-chord position s and offset d of each point; least squares d = a + b s + c s^2.
  double S[5] = {0, 0, 0, 0, 0}, T[3] = {0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const double sx = gx[k] - gx[0], sy = gy[k] - gy[0];
    const double s = (sx * cx + sy * cy) / lg / lg - 0.5;  // -0.5 .. 0.5
    const double d = (sx * cy - sy * cx) / lg;
    double sp = 1;
    for (int q = 0; q < 5; ++q) {
      S[q] += sp;
      if (q < 3) T[q] += sp * d;
      sp *= s;
    }
  }
  // Solve the 3 x 3 normal equations (Cramer's rule).
  const double A[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
  auto det3 = [](const double M[3][3]) {
    return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
           M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
  };
  const double D = det3(A);
  if (std::fabs(D) < 1e-12) return false;
  double A2[3][3];
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) A2[r][q] = q == 2 ? T[r] : A[r][q];
  const double c2 = det3(A2) / D;             // d'' / 2 in units of the chord
  const double bend = std::fabs(c2) * 0.25;   // sagitta of the fitted parabola over the chord (mm)
  const double ring_sag = lg * lg / (8.0 * p_.circle_radius_mm);
  const double noise = 0.35 * p_.line_width_mm / w;  // a third of a pixel across the line, on the ground
  return ring_sag >= 3.0 * noise && bend >= 0.5 * ring_sag;
}

void LineDetector::drop_ring_pieces(const Camera& cam) {
  // Judged against all lines first (another line explains the white it crosses), then removed.
  std::uint64_t ring = 0;
  const int n = std::min(n_lines_, 64);
  for (int i = 0; i < n; ++i)
    if (ring_piece(cam, lines_[i]) || curved_on_ground(cam, lines_[i])) ring |= std::uint64_t{1} << i;
  int keep = 0;
  for (int i = 0; i < n_lines_; ++i)
    if (i >= 64 || !(ring >> i & 1)) {
      lid_[keep] = lid_[i];
      lparent_[keep] = lparent_[i];
      lines_[keep++] = lines_[i];
    }
  n_lines_ = keep;
  drop_orphans();
}

}  // namespace cmdash
