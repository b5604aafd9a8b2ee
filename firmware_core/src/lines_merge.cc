// Step 7: whole lines from the candidates, merged and checked along their length (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

void LineDetector::build_lines(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // Best pairs first; a border takes part in several pairs only over distinct stretches (a T's bar).
  std::sort(pairs_.begin(), pairs_.begin() + n_pairs_, [](const Pair& x, const Pair& y) { return x.score < y.score; });
  for (int k = 0; k < n_pairs_; ++k) {
    const Pair& P = pairs_[k];
    const Piece& A = pieces_[P.a];
    const Piece& B = pieces_[P.b];
    // Reject a pair whose stretch of A or B another accepted pair already uses.
    bool clash = false;
    for (int q = 0; q < k && !clash; ++q) {
      const Pair& Q = pairs_[q];
      if (Q.score < 0) continue;  // a rejected pair
      if (Q.a == P.a || Q.b == P.b || Q.a == P.b || Q.b == P.a) {
        const int shared = (Q.a == P.a || Q.b == P.a) ? P.a : P.b;
        const Piece& S = pieces_[shared];
        auto span_on = [&](const Pair& X, double* l, double* h) {
          // X's overlap mapped onto S's axis.
          const Piece& XA = pieces_[X.a];
          const double ax0 = XA.cx + X.lo * XA.tx, ay0 = XA.cy + X.lo * XA.ty;
          const double ax1 = XA.cx + X.hi * XA.tx, ay1 = XA.cy + X.hi * XA.ty;
          const double s0 = (ax0 - S.cx) * S.tx + (ay0 - S.cy) * S.ty;
          const double s1 = (ax1 - S.cx) * S.tx + (ay1 - S.cy) * S.ty;
          *l = std::min(s0, s1);
          *h = std::max(s0, s1);
        };
        double pl, ph, ql, qh;
        span_on(P, &pl, &ph);
        span_on(Q, &ql, &qh);
        const double ov = std::min(ph, qh) - std::max(pl, ql);
        if (ov > 0.25 * (ph - pl)) clash = true;
      }
    }
    if (clash) {
      pairs_[k].score = -1;
      continue;
    }
    double nx = A.nx - B.nx, ny = A.ny - B.ny;
    const double nl = len2(nx, ny);
    nx /= nl;
    ny /= nl;
    const double tx = -ny, ty = nx;
    // Each end: the mean of both borders' ends where they end together (a cap, a corner, the image
    // edge), else where the shorter one stops (a T's bar seen from the stem side).
    const double a0 = (A.cx + A.s0 * A.tx) * tx + (A.cy + A.s0 * A.ty) * ty;
    const double a1 = (A.cx + A.s1 * A.tx) * tx + (A.cy + A.s1 * A.ty) * ty;
    const double bh = (B.cx + B.s0 * B.tx) * tx + (B.cy + B.s0 * B.ty) * ty;
    const double bl = (B.cx + B.s1 * B.tx) * tx + (B.cy + B.s1 * B.ty) * ty;
    const double mx = A.cx + 0.5 * (P.lo + P.hi) * A.tx, my = A.cy + 0.5 * (P.lo + P.hi) * A.ty;
    const double d = B.c - (B.nx * mx + B.ny * my);
    double w = d;
    projected_line_width(cam, mx - 0.5 * d * A.nx, my - 0.5 * d * A.ny, A.tx, A.ty, p_.line_width_mm, &w);
    const double tol = w + 2.0;
    Cand* L = new_cand(nx, ny, (A.c - B.c) / nl, std::fabs(a0 - bl) <= tol ? 0.5 * (a0 + bl) : std::max(a0, bl),
                       std::fabs(a1 - bh) <= tol ? 0.5 * (a1 + bh) : std::min(a1, bh));
    if (L == nullptr) break;
    L->width = d;
    L->wexp = w;
    L->weight = std::max(P.hi - P.lo, 1.0);
    L->green[0] = A.green;
    L->green[1] = B.green;
  }
  {
    // The frame's paint width, from the border pairs found so far (before the edge and thin candidates,
    // whose widths are not measured between two borders).
    const int n = std::min(n_cands_, static_cast<int>(pw_.size()) / 3);
    float* meas = pw_.data();
    float* expd = meas + n;
    for (int i = 0; i < n; ++i) {
      meas[i] = static_cast<float>(cands_[i].width);
      expd[i] = static_cast<float>(cands_[i].wexp);
    }
    paint_mm_ = frame_paint_width_mm(p_, meas, expd, n, expd + n, &stats_.paint_lines);
    stats_.paint_mm = static_cast<float>(paint_mm_);
  }
  if (p_.edge_lines != 0) edge_candidates(cam);
  thin_candidates(cam, occluders, n_occluders);
  stats_.line_candidates = n_cands_;
  // Merge collinear candidates: a line broken by a crossing, a T, a thin line's mixed pixels, or noise.
  // Two merge when one line fits both (all four ends near the joint least-squares line) and the gap
  // between them is small, or only green or unknown pixels lie in a longer gap.
  bool changed = true;
  while (changed) {
    changed = false;
    for (int i = 0; i < n_cands_; ++i) {
      if (!cands_[i].alive) continue;
      for (int j = i + 1; j < n_cands_; ++j) {
        Cand& X = cands_[i];
        Cand& Y = cands_[j];
        if (!Y.alive) continue;
        Sums m;
        m.n = X.sn + Y.sn;
        m.sx = X.sx + Y.sx;
        m.sy = X.sy + Y.sy;
        m.sxx = X.sxx + Y.sxx;
        m.sxy = X.sxy + Y.sxy;
        m.syy = X.syy + Y.syy;
        double mx, my, tx, ty, rms;
        fit_line(m, &mx, &my, &tx, &ty, &rms);
        if (tx * X.tx + ty * X.ty < 0) {
          tx = -tx;
          ty = -ty;
        }
        const double nx = ty, ny = -tx, cc = nx * mx + ny * my;
        double ex[4], ey[4];
        ex[0] = X.s0 * X.tx + X.c * X.nx;
        ey[0] = X.s0 * X.ty + X.c * X.ny;
        ex[1] = X.s1 * X.tx + X.c * X.nx;
        ey[1] = X.s1 * X.ty + X.c * X.ny;
        ex[2] = Y.s0 * Y.tx + Y.c * Y.nx;
        ey[2] = Y.s0 * Y.ty + Y.c * Y.ny;
        ex[3] = Y.s1 * Y.tx + Y.c * Y.nx;
        ey[3] = Y.s1 * Y.ty + Y.c * Y.ny;
        const double wmax = std::max(X.wexp, Y.wexp);
        const double tol = std::max(p_.line_merge_offset_px, 0.5 * wmax);
        bool near = true;
        double s[4];
        for (int k = 0; k < 4; ++k) {
          near = near && std::fabs(nx * ex[k] + ny * ey[k] - cc) <= tol;
          s[k] = tx * ex[k] + ty * ey[k];
        }
        if (!near) continue;
        {
          // A candidate shorter than the line is wide (a fragment of a junction, where borders of two
          // lines meet) joins only a line it runs along; else it would turn the joint fit.
          const Cand& S = X.s1 - X.s0 < Y.s1 - Y.s0 ? X : Y;
          if (S.s1 - S.s0 < S.wexp && std::fabs(X.tx * Y.tx + X.ty * Y.ty) < std::cos(p_.merge_angle_deg * kDeg))
            continue;
        }
        const double xlo = std::min(s[0], s[1]), xhi = std::max(s[0], s[1]);
        const double ylo = std::min(s[2], s[3]), yhi = std::max(s[2], s[3]);
        const double gap = std::max(ylo - xhi, xlo - yhi);
        if (gap > p_.line_merge_gap_widths * wmax + 4.0) {
          // A longer gap: bridged only when short on the ground and nothing but green or unknown is in it.
          const double g0 = ylo > xhi ? xhi : yhi, g1 = ylo > xhi ? ylo : xlo;
          const double ax = g0 * tx + cc * nx, ay = g0 * ty + cc * ny, bx = g1 * tx + cc * nx, by = g1 * ty + cc * ny;
          double gax, gay, gbx, gby;
          if (!ground(cam, ax, ay, &gax, &gay) || !ground(cam, bx, by, &gbx, &gby)) continue;
          if (len2(gbx - gax, gby - gay) > p_.line_merge_gap_mm) continue;
          if (!gap_bridgeable(ax, ay, bx, by)) continue;
        }
        const double wx = X.weight, wy = Y.weight;
        X.nx = nx;
        X.ny = ny;
        X.c = cc;
        X.tx = tx;
        X.ty = ty;
        X.s0 = std::min(xlo, ylo);
        X.s1 = std::max(xhi, yhi);
        X.sn = m.n;
        X.sx = m.sx;
        X.sy = m.sy;
        X.sxx = m.sxx;
        X.sxy = m.sxy;
        X.syy = m.syy;
        X.width = (wx * X.width + wy * Y.width) / (wx + wy);
        X.wexp = (wx * X.wexp + wy * Y.wexp) / (wx + wy);
        X.green[0] = std::min(X.green[0], Y.green[0]);
        X.green[1] = std::min(X.green[1], Y.green[1]);
        X.weight = wx + wy;
        X.pieces += Y.pieces;
        X.thin += Y.thin;
        Y.alive = false;
        changed = true;
      }
    }
  }
  // A merged line is checked again along its whole length: carpet on both sides and white along its
  // middle for most of it (collinear dashes of a far line pass; dashes of white speckle lined up by
  // chance do not). Where a robot or the ball stands beside it the carpet is hidden, not missing: those
  // samples are not judged (the line is cut where they hide its middle, step 11), unless they are most.
  for (int i = 0; i < n_cands_; ++i) {
    Cand& X = cands_[i];
    if (!X.alive || X.pieces < 2) continue;
    const double len = X.s1 - X.s0;
    const int ns = std::max(4, std::min(48, static_cast<int>(len)));
    // The line's half width along it: perspective changes it (a near line is many times wider at its
    // near end), so the measured mean is scaled by the projected width at each end, interpolated.
    double we[2] = {X.wexp, X.wexp};
    for (int e = 0; e < 2; ++e) {
      const double se = e == 0 ? X.s0 : X.s1;
      double w;
      if (projected_line_width(cam, se * X.tx + X.c * X.nx, se * X.ty + X.c * X.ny, X.tx, X.ty, p_.line_width_mm, &w))
        we[e] = w;
    }
    const double wscale = X.width / std::max(X.wexp, 0.5);
    int green[2] = {0, 0}, judged[2] = {0, 0}, hidden[2] = {0, 0}, white = 0;
    for (int k = 0; k < ns; ++k) {
      const double f = (k + 0.5) / ns, s = X.s0 + f * len;
      const double hwid = 0.5 * std::max(wscale * (we[0] + f * (we[1] - we[0])), 1.0);
      const double px = s * X.tx + X.c * X.nx, py = s * X.ty + X.c * X.ny;
      white += code_at(px, py) == kWhite || ridge_near(px, py);
      for (int side = 0; side < 2; ++side) {
        const double sg = side == 0 ? 1 : -1;
        for (double o = hwid + 0.2; o <= hwid + p_.green_search_px + 1e-9; o += 1.0) {
          const std::uint8_t cde = code_at(px + sg * o * X.nx, py + sg * o * X.ny);
          if (cde == kUnknown || (cde == kWhite && o < hwid + 1.5)) continue;
          if (cde == kVoid) break;
          // A robot or the ball standing beside the line hides the carpet there (inside a robot's box, its
          // white legs too: the same carpet-up-to-a-leg the border check allows, step 5).
          if (cde == kOther ||
              (cde == kWhite && in_box(px + sg * o * X.nx, py + sg * o * X.ny))) {
            ++hidden[side];
            break;
          }
          ++judged[side];
          bool run = cde == kGreen;
          for (int r = 1; r < p_.green_run_px && run; ++r) {
            const std::uint8_t c2 = code_at(px + sg * (o + r) * X.nx, py + sg * (o + r) * X.ny);
            if (r >= 2 && c2 == kOther) break;  // carpet up to the ball or a robot standing beside the line
            run = c2 == kGreen || c2 == kVoid;
          }
          green[side] += run;
          break;
        }
      }
    }
    for (int side = 0; side < 2; ++side) {
      if (judged[side] > 0 && green[side] < p_.min_green_fraction * judged[side]) X.alive = false;
      if (2 * hidden[side] > ns) X.alive = false;  // mostly hidden: nothing to judge it by
    }
    if (white < 0.5 * ns) X.alive = false;
  }
  // Lines lying mostly inside a robot's box are its white legs and body.
  for (int i = 0; i < n_cands_ && n_occluders > 0; ++i) {
    Cand& X = cands_[i];
    if (!X.alive) continue;
    const int ns = 16;
    const double len = X.s1 - X.s0;
    for (int q = 0; q < n_occluders && X.alive; ++q) {
      // A leg is shorter than its robot is tall; a field line seen behind a robot usually crosses it.
      // Legs stand roughly upright in the image (within about 25 degrees: the camera's roll and the
      // legs' lean; a line at 55 degrees between them is no leg).
      const ImageBox& B = occluders[q];
      if (len > B.v1 - B.v0 + 1 || std::fabs(X.ty) < 0.9) continue;
      // A leg stands in its robot's box (the box holds the feet): a line running on below it is none.
      const double vlow = std::max(X.s0 * X.ty + X.c * X.ny, X.s1 * X.ty + X.c * X.ny);
      if (vlow > B.v1 + std::max(3.0, X.wexp)) continue;
      int n_in = 0;
      for (int k = 0; k < ns; ++k) {
        const double s = X.s0 + (k + 0.5) * len / ns;
        n_in += inside(B, s * X.tx + X.c * X.nx, s * X.ty + X.c * X.ny, 1.0);
      }
      if (n_in < p_.occluded_fraction * ns) continue;
      // A leg stands upright at one distance: it is as wide at its top as at its foot. A line on the
      // ground widens towards the camera as perspective says: when its two ends' white widths follow the
      // projected ones (a clear ratio of 1.5 or more), it is a line seen past the robot. Each end's white
      // width is the narrowest of three across its end part: a leg standing beside the line there adds
      // its own white to some of them, never takes the line's away.
      double wp[2], wm[2];
      bool ok = true;
      for (int e = 0; e < 2 && ok; ++e) {
        const double se = e == 0 ? X.s0 + 0.15 * len : X.s1 - 0.15 * len;
        const double px = se * X.tx + X.c * X.nx, py = se * X.ty + X.c * X.ny;
        ok = projected_line_width(cam, px, py, X.tx, X.ty, p_.line_width_mm, &wp[e]);
        wm[e] = 1e9;
        for (int k = -1; k <= 1 && ok; ++k) {
          const double sk = se + (e == 0 ? 1.0 : -1.0) * 0.1 * k * len;
          const double qx = sk * X.tx + X.c * X.nx, qy = sk * X.ty + X.c * X.ny;
          int run[2] = {0, 0};  // white from the centre line outwards, each side
          for (int side = 0; side < 2; ++side) {
            const double sg = side == 0 ? 1.0 : -1.0;
            while (run[side] < 64 &&
                   code_at(qx + sg * (run[side] + 1) * X.nx, qy + sg * (run[side] + 1) * X.ny) == kWhite)
              ++run[side];
          }
          wm[e] = std::min(wm[e], run[0] + run[1] + 1.0);
        }
      }
      if (ok) {
        const double rp = std::max(wp[0], wp[1]) / std::max(std::min(wp[0], wp[1]), 0.5);
        const double rm = (wp[0] > wp[1] ? wm[0] / std::max(wm[1], 1.0) : wm[1] / std::max(wm[0], 1.0));
        if (rp >= 1.5 && rm >= 1.0 + 0.6 * (rp - 1.0)) continue;
        // Or, on a short stretch, in pixels: the projected widths differ by at least 3 px (three times a
        // width's +-1 px of quantisation, two borders) and the white follows most of the difference.
        const double dp = std::fabs(wp[0] - wp[1]), dm = wp[0] > wp[1] ? wm[0] - wm[1] : wm[1] - wm[0];
        if (dp >= 3.0 && dm >= 0.6 * dp) continue;
      }
      X.alive = false;
    }
  }
  for (int i = 0; i < n_cands_; ++i) {
    Cand& X = cands_[i];
    X.keep = 0;
    if (!X.alive) continue;
    {
      // Where the line is projected under thin_min_width_px wide it is not seen (the visibility limit;
      // an aliased far line still shows there as a row of whole pixels): an end beyond it is clipped
      // back to it, a line beyond it at both ends is dropped.
      double w;
      const bool w0 = seen_wide(cam, X.nx, X.ny, X.c, X.s0, &w), w1 = seen_wide(cam, X.nx, X.ny, X.c, X.s1, &w);
      if (!w0 && !w1) {
        X.alive = false;
        continue;
      }
      if (!w0) X.s0 = wide_to(cam, X.nx, X.ny, X.c, X.s1, X.s0, 10);
      if (!w1) X.s1 = wide_to(cam, X.nx, X.ny, X.c, X.s0, X.s1, 10);
    }
    // A line under a pixel wide needs more length to stand out from chance alignments of speckle.
    const double min_len = X.wexp < 1.0 ? p_.thin_line_length_factor * p_.min_line_px : p_.min_line_px;
    const double len = X.s1 - X.s0;
    if (len < min_len && (p_.min_collinear_px <= 0 || len < p_.min_collinear_px)) continue;
    if (len < X.wexp) continue;  // shorter than wide: a patch of white, not a piece of a line
    if (len < min_len) {
      // A short piece narrower than the visibility limit at both ends is too faint to count on.
      double w0 = 0, w1 = 0;
      projected_line_width(cam, X.s0 * X.tx + X.c * X.nx, X.s0 * X.ty + X.c * X.ny, X.tx, X.ty, paint_mm_, &w0);
      projected_line_width(cam, X.s1 * X.tx + X.c * X.nx, X.s1 * X.ty + X.c * X.ny, X.tx, X.ty, paint_mm_, &w1);
      if (std::max(w0, w1) < p_.thin_min_width_px) continue;
    }
    bool ringlike = false;
    if (X.thin == X.pieces) {
      // Made of thin runs alone: far away, where the centre circle's ring looks flat in the image too.
      // Shorter on the ground than the ring's outer diameter, it may be a piece of it.
      double gx0, gy0, gx1, gy1;
      const double dmin = p_.thin_min_ground_factor * 2 * (p_.circle_radius_mm + 0.5 * p_.line_width_mm);
      ringlike = !ground(cam, X.s0 * X.tx + X.c * X.nx, X.s0 * X.ty + X.c * X.ny, &gx0, &gy0) ||
                 !ground(cam, X.s1 * X.tx + X.c * X.nx, X.s1 * X.ty + X.c * X.ny, &gx1, &gy1) ||
                 (len2(gx1 - gx0, gy1 - gy0) < dmin &&
                  (p_.thin_ring_partner == 0 || ring_partner(cam, 0.5 * (gx0 + gx1), 0.5 * (gy0 + gy1), X)));
    }
    // A possible ring piece is kept only as the continuation of a line (no field line is tangent to the
    // ring, so a ring piece is never collinear with one), never alone nor as a corner's arm.
    X.keep = ringlike ? 4 : len >= min_len ? 1 : 2;
  }
  // A short line is kept when it continues a line long enough alone: on its centre line (both ends
  // within the merge tolerance), in its direction. It is a piece of that line seen past an occluder (a
  // robot's legs) that the merge could not bridge; speckle lined up with a real line by chance is rare.
  const double cos_merge = std::cos(p_.merge_angle_deg * kPi / 180.0);
  for (int i = 0; i < n_cands_; ++i) {
    Cand& X = cands_[i];
    if (X.keep != 2 && X.keep != 4) continue;
    const bool ringlike = X.keep == 4;
    X.keep = 0;
    const double ex[2] = {X.s0 * X.tx + X.c * X.nx, X.s1 * X.tx + X.c * X.nx};
    const double ey[2] = {X.s0 * X.ty + X.c * X.ny, X.s1 * X.ty + X.c * X.ny};
    for (int j = 0; j < n_cands_; ++j) {
      const Cand& Y = cands_[j];
      if (Y.keep != 1 || std::fabs(X.tx * Y.tx + X.ty * Y.ty) < cos_merge) continue;
      const double tol = std::max(p_.line_merge_offset_px, 0.5 * std::max(X.wexp, Y.wexp));
      if (std::fabs(Y.nx * ex[0] + Y.ny * ey[0] - Y.c) <= tol && std::fabs(Y.nx * ex[1] + Y.ny * ey[1] - Y.c) <= tol) {
        X.keep = 3;
        X.parent = j;
        break;
      }
    }
    if (X.keep == 0 && !ringlike && p_.short_corner_lines != 0) {
      // ...or when it makes a field corner with one (an L's or T's short arm, cut by the image edge or
      // seen end-on): a right angle on the ground, the centre lines meeting at an end of at least one of
      // them and within reach of the other, on white.
      double gx0, gy0, gx1, gy1;
      if (!ground(cam, ex[0], ey[0], &gx0, &gy0) || !ground(cam, ex[1], ey[1], &gx1, &gy1)) continue;
      const double ang_tol = p_.corner_ground_angle_tol_deg * kDeg;
      for (int j = 0; j < n_cands_ && X.keep == 0; ++j) {
        const Cand& Y = cands_[j];
        if (Y.keep != 1) continue;
        const double fx[2] = {Y.s0 * Y.tx + Y.c * Y.nx, Y.s1 * Y.tx + Y.c * Y.nx};
        const double fy[2] = {Y.s0 * Y.ty + Y.c * Y.ny, Y.s1 * Y.ty + Y.c * Y.ny};
        double hx0, hy0, hx1, hy1;
        if (!ground(cam, fx[0], fy[0], &hx0, &hy0) || !ground(cam, fx[1], fy[1], &hx1, &hy1)) continue;
        const double ga = std::fabs(angle_between(gx1 - gx0, gy1 - gy0, hx1 - hx0, hy1 - hy0));
        if (std::fabs(ga - kPi / 2) > ang_tol) continue;
        // Where the other's centre line crosses each, along its own axis.
        const double den = X.tx * Y.ty - X.ty * Y.tx;
        if (std::fabs(den) < 0.1) continue;
        // Intersection p with nX . p = cX and nY . p = cY.
        const double det = X.nx * Y.ny - X.ny * Y.nx;
        const double px = (X.c * Y.ny - Y.c * X.ny) / det, py = (X.nx * Y.c - Y.nx * X.c) / det;
        if (px < -0.5 || py < -0.5 || px > width_ - 0.5 || py > height_ - 0.5) continue;
        const double sin_img = std::fabs(den);
        auto where = [&](const Cand& L, const Cand& O) {
          const double t = px * L.tx + py * L.ty;
          const double over = std::max(p_.corner_end_px, L.wexp + 1.0);
          const double shortd = over + 2.0 * O.wexp / std::max(sin_img, 0.25) + 2.0;
          if (t < L.s0 - shortd || t > L.s1 + shortd) return -1;
          return t <= L.s0 + over || t >= L.s1 - over ? 0 : 1;
        };
        const int wx = where(X, Y), wy = where(Y, X);
        if (wx < 0 || wy < 0 || (wx == 1 && wy == 1)) continue;
        bool white = false;
        for (int dy = -1; dy <= 1 && !white; ++dy)
          for (int dx = -1; dx <= 1 && !white; ++dx) white = code_at(px + dx, py + dy) == kWhite;
        if (white) {
          X.keep = 3;
          X.parent = j;
        }
      }
    }
    if (X.keep == 0 && !ringlike && p_.short_occluded_lines != 0 && X.thin < X.pieces) {
      // ...or when a line the border pairs saw ends at a robot the robot stage found: it comes out from
      // under the robot's box (one end in it, the other out), or just past one end, on its centre line, a
      // pixel of the robot (neither white, carpet nor void) in its box. The line goes on under the robot;
      // its visible stub is what there is. Without the robots' boxes no stub is kept for this.
      const double reach = std::max(3.0, X.wexp + 1.0);
      for (int e = 0; e < 2 && X.keep == 0; ++e) {
        const double sgn = e == 0 ? -1.0 : 1.0;
        int hit = 0;
        // The stub comes out from under the robot: this end in its box, the other out of it.
        for (int q = 0; q < n_occluders && hit == 0; ++q)
          hit = inside(occluders[q], ex[e], ey[e], 1.0) && !inside(occluders[q], ex[1 - e], ey[1 - e], 1.0);
        for (double r = 1.0; r <= reach && hit == 0; r += 1.0) {
          const double px = ex[e] + sgn * r * X.tx, py = ey[e] + sgn * r * X.ty;
          if (code_at(px, py) != kOther) continue;
          hit = inside_any(occluders, n_occluders, px, py, 1.0);
        }
        if (hit) X.keep = 3, X.parent = -1;
      }
    }
  }
  const int lcap = static_cast<int>(lines_.size());
  for (int i = 0; i < n_cands_; ++i) {
    const Cand& X = cands_[i];
    if (X.keep != 1 && X.keep != 3) continue;
    if (n_lines_ >= lcap) {
      stats_.overflow_lines = true;
      break;
    }
    lid_[n_lines_] = i;
    lparent_[n_lines_] = X.keep == 3 ? X.parent : -1;
    LinePercept& L = lines_[n_lines_++];
    const double e[2][2] = {{X.s0 * X.tx + X.c * X.nx, X.s0 * X.ty + X.c * X.ny},
                            {X.s1 * X.tx + X.c * X.nx, X.s1 * X.ty + X.c * X.ny}};
    L.has_robot = true;
    for (int k = 0; k < 2; ++k) set_line_end(cam, L, k, e[k][0], e[k][1]);
    L.width_px = static_cast<float>(X.width);
    L.expected_width_px = static_cast<float>(X.wexp);
    L.green[0] = X.green[0];
    L.green[1] = X.green[1];
    L.pieces = X.pieces;
  }
}

bool LineDetector::on_other_line(const LinePercept& self, double u, double v) const {
  for (int j = 0; j < n_lines_; ++j) {
    const LinePercept& O = lines_[j];
    if (&O == &self) continue;
    const double pu = O.image[1][0] - O.image[0][0], pv = O.image[1][1] - O.image[0][1];
    const double l2 = std::max(pu * pu + pv * pv, 1e-12);
    const double t = std::clamp(((u - O.image[0][0]) * pu + (v - O.image[0][1]) * pv) / l2, 0.0, 1.0);
    const double d = len2(O.image[0][0] + t * pu - u, O.image[0][1] + t * pv - v);
    if (d <= 0.5 * std::max(O.width_px, O.expected_width_px) + 1.5) return true;
  }
  return false;
}

void LineDetector::drop_orphans() {
  // A short piece was kept as the continuation (or corner arm) of a longer line: when that line turns
  // out to be no field line (a piece of the centre circle), the piece goes with it.
  int keep = 0;
  for (int i = 0; i < n_lines_; ++i) {
    bool ok = lparent_[i] < 0;
    for (int j = 0; j < n_lines_ && !ok; ++j) ok = lid_[j] == lparent_[i];
    if (ok) {
      lid_[keep] = lid_[i];
      lparent_[keep] = lparent_[i];
      lines_[keep++] = lines_[i];
    }
  }
  n_lines_ = keep;
}

void LineDetector::split_hidden(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // A line seen behind a robot's legs or the ball is merged across them (its pieces are collinear), but
  // it is seen only between them: it is reported as the pieces that are seen. Hidden = the class map
  // shows something other than line, carpet or mixed pixels on the line's middle, or, inside a robot's
  // box, white wider than the line on both sides of it (a leg standing in front of it).
  if (p_.hidden_split_px <= 0) return;
  constexpr int kMaxRuns = 16;
  const int cap = static_cast<int>(lines_.size());
  const int n0 = n_lines_;
  for (int i = 0; i < n0; ++i) {
    const LinePercept L = lines_[i];
    const double u0 = L.image[0][0], v0 = L.image[0][1];
    const double du = L.image[1][0] - u0, dv = L.image[1][1] - v0;
    const double len = len2(du, dv);
    if (len < 2 * p_.min_visible_px) continue;
    const double nu = -dv / len, nv = du / len;
    const double side = 0.5 * std::max({static_cast<double>(L.width_px), static_cast<double>(L.expected_width_px), 1.0}) + 1.5;
    auto blocked = [&](double u, double v) {
      const std::uint8_t c = code_at(u, v);
      return c == kWhite || c == kOther;
    };
    auto is_hidden = [&](double u, double v) {
      if (code_at(u, v) == kOther) return true;
      return inside_any(occluders, n_occluders, u, v) && blocked(u + side * nu, v + side * nv) && blocked(u - side * nu, v - side * nv);
    };
    const double step = 0.5;
    const int ns = static_cast<int>(len / step) + 1;
    double run_lo[kMaxRuns], run_hi[kMaxRuns];
    int nr = 0;
    bool cut = false;
    double vis_lo = -1, vis_hi = -1, hid_lo = -1;  // the current visible run; the start of a hidden run
    for (int k = 0; k <= ns; ++k) {
      const double s = std::min(k * step, len);
      const bool hidden = k < ns && is_hidden(u0 + s * du / len, v0 + s * dv / len);
      if (hidden) {
        if (hid_lo < 0) hid_lo = s;
        continue;
      }
      if (hid_lo >= 0) {
        // A hidden run ends here (or at the line's end): long enough, it cuts the line.
        const bool at_end = k == ns;
        if (s - hid_lo >= p_.hidden_split_px || vis_lo < 0 || at_end) {
          if (vis_lo >= 0 && nr < kMaxRuns) {
            run_lo[nr] = vis_lo;
            run_hi[nr] = vis_hi;
            ++nr;
          }
          cut = cut || s - hid_lo >= p_.hidden_split_px;
          vis_lo = -1;
        }
        hid_lo = -1;
      }
      if (k == ns) break;
      if (vis_lo < 0) vis_lo = s;
      vis_hi = s;
    }
    if (vis_lo >= 0 && nr < kMaxRuns) {
      run_lo[nr] = vis_lo;
      run_hi[nr] = std::min(vis_hi + step, len);
      ++nr;
    }
    if (!cut) continue;
    int first = -1, made = 0;
    int idx[kMaxRuns];
    for (int r = 0; r < nr; ++r) {
      if (run_hi[r] - run_lo[r] < p_.min_visible_px) continue;
      int dst;
      if (first < 0) {
        dst = first = i;
      } else if (n_lines_ < cap) {
        dst = n_lines_++;
      } else {
        stats_.overflow_lines = true;
        break;
      }
      LinePercept& P = lines_[dst];
      P = L;
      const double se[2] = {run_lo[r], run_hi[r]};
      for (int e = 0; e < 2; ++e) set_line_end(cam, P, e, u0 + se[e] * du / len, v0 + se[e] * dv / len);
      idx[made++] = dst;
    }
    if (made == 0) continue;  // nothing long enough seen: left whole
    // Corners made with the line name the piece they are at.
    for (int c = 0; c < n_corners_; ++c) {
      CornerPercept& K = corners_[c];
      for (int* which : {&K.line_a, &K.line_b}) {
        if (*which != i) continue;
        double best = 1e30;
        for (int m = 0; m < made; ++m) {
          const LinePercept& P = lines_[idx[m]];
          const double pu = P.image[1][0] - P.image[0][0], pv = P.image[1][1] - P.image[0][1];
          const double l2 = std::max(pu * pu + pv * pv, 1e-12);
          const double t = std::clamp(((K.image[0] - P.image[0][0]) * pu + (K.image[1] - P.image[0][1]) * pv) / l2,
                                      0.0, 1.0);
          const double d = len2(P.image[0][0] + t * pu - K.image[0], P.image[0][1] + t * pv - K.image[1]);
          if (d < best) {
            best = d;
            *which = idx[m];
          }
        }
      }
    }
  }
}

double LineDetector::luma_at(double u, double v) const {
  // Bilinear Y at (u, v), pixel centres at integers, clamped to the image.
  const ImageView& Y = *luma_;
  u = std::clamp(u, 0.0, width_ - 1.0);
  v = std::clamp(v, 0.0, height_ - 1.0);
  const int x = static_cast<int>(u), y = static_cast<int>(v);
  const int x1 = std::min(x + 1, width_ - 1), y1 = std::min(y + 1, height_ - 1), ch = Y.channels;
  const double fx = u - x, fy = v - y;
  const std::uint8_t* r0 = Y.row(y);
  const std::uint8_t* r1 = Y.row(y1);
  return (1 - fy) * ((1 - fx) * r0[x * ch] + fx * r0[x1 * ch]) + fy * ((1 - fx) * r1[x * ch] + fx * r1[x1 * ch]);
}

void LineDetector::continue_past_robots(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // A line that ends at a robot's box goes on behind the robot, and is seen again between its legs and
  // just past it, in pieces often too short to be found alone, and merged in the class map with the legs'
  // white. Along the line's own centre line, onwards through the box and a line length past it, a piece
  // is where the middle is white (the class map) and a ridge in Y: brighter than the Y either side of the
  // line's projected width by past_robot_ridge contrasts (the legs' white is the robot's, in its shade; a
  // leg in front of the line is as bright at the middle as beside it). The sides are white or carpet,
  // not the robot's colours. Each piece at least min_visible_px long that no line found already covers
  // is reported, as a continuation of the line.
  const double C = stats_.thin_contrast;
  if (luma_ == nullptr || n_occluders <= 0 || p_.past_robot_ridge <= 0 || C <= 0) return;
  const int cap = static_cast<int>(lines_.size());
  const int n0 = n_lines_;
  for (int i = 0; i < n0; ++i) {
    const LinePercept L = lines_[i];
    const double du = L.image[1][0] - L.image[0][0], dv = L.image[1][1] - L.image[0][1];
    const double len = len2(du, dv);
    if (len < p_.min_line_px) continue;
    const double tu = du / len, tv = dv / len, nu = -tv, nv = tu;
    const double wl = std::max(static_cast<double>(L.expected_width_px), 1.0);
    for (int e = 0; e < 2; ++e) {
      const double eu = L.image[e][0], ev = L.image[e][1];
      const double sg = e == 0 ? -1.0 : 1.0;  // onwards from this end
      const double reach = std::max(3.0, wl + 1.0);
      int q = -1;
      for (int k = 0; k < n_occluders && q < 0; ++k)
        if (inside(occluders[k], eu + sg * reach * tu, ev + sg * reach * tv, 1.0)) q = k;
      if (q < 0) continue;
      const ImageBox& B = occluders[q];
      // How far the centre line runs on in the box grown by a line length, from this end.
      double smax = 0;
      for (double s = 1.0; s < 400; s += 1.0) {
        const double u = eu + sg * s * tu, v = ev + sg * s * tv;
        if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) break;
        if (!inside(B, u, v, p_.min_line_px)) {
          if (s > reach + 1) break;
          continue;
        }
        smax = s;
      }
      constexpr double kStep = 0.5;
      double run0 = -1, last = -1;
      bool extended = false;  // only the first piece may continue the line itself
      for (double s = 1.0; s <= smax + 2.0; s += kStep) {
        bool seen = false;
        const double u = eu + sg * s * tu, v = ev + sg * s * tv;
        double w;
        const std::uint8_t cc = code_at(u, v);
        // The middle is white, or, for a line under thin_max_width_px, mixed (white, unknown or carpet).
        if (s <= smax && cc != kOther && cc != kVoid && projected_line_width(cam, u, v, tu, tv, p_.line_width_mm, &w) &&
            w >= p_.thin_min_width_px && (cc == kWhite || w < p_.thin_max_width_px)) {
          const double o = 0.5 * std::max(w, 1.0) + 1.5;
          const std::uint8_t c1 = code_at(u + o * nu, v + o * nv), c2 = code_at(u - o * nu, v - o * nv);
          if (c1 != kOther && c1 != kVoid && c2 != kOther && c2 != kVoid) {
            const double ym = luma_at(u, v);
            const double side = std::max(luma_at(u + o * nu, v + o * nv), luma_at(u - o * nu, v - o * nv));
            seen = ym - side >= p_.past_robot_ridge * C * std::min(w, 1.0);
          }
        }
        if (seen) {
          if (run0 < 0) run0 = s;
          last = s;
          continue;
        }
        if (run0 < 0 || s - last <= 1.0 + 1e-9) continue;  // a gap of a pixel or less does not end a piece
        const bool run0_first = run0 <= 1.0 + kStep + 1e-9 && !extended;
        extended = true;
        const double a = run0 - 0.5 * kStep, b = last + 0.5 * kStep;
        run0 = -1;
        if (b - a < p_.min_visible_px) continue;
        // Already found (the line beyond the robot, long enough alone)?
        const double mu = eu + sg * 0.5 * (a + b) * tu, mv = ev + sg * 0.5 * (a + b) * tv;
        if (on_other_line(L, mu, mv)) continue;
        if (run0_first) {
          // Seen from the line's end on: no gap, so the line itself goes on (in front of the robot).
          set_line_end(cam, lines_[i], e, eu + sg * b * tu, ev + sg * b * tv);
          continue;
        }
        if (n_lines_ >= cap) {
          stats_.overflow_lines = true;
          return;
        }
        lid_[n_lines_] = lid_[i];
        lparent_[n_lines_] = lid_[i];
        LinePercept& P = lines_[n_lines_++];
        P = L;
        P.has_robot = true;
        P.pieces = 1;
        for (int k = 0; k < 2; ++k) set_line_end(cam, P, k, eu + sg * (k == 0 ? a : b) * tu, ev + sg * (k == 0 ? a : b) * tv);
      }
    }
  }
}

}  // namespace cmdash
