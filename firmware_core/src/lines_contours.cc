// Step 2-4: contours of the white regions, split into straight pieces, arcs (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

void LineDetector::trace_contours() {
  std::memset(visited_.data(), 0, visited_.size());
  const int cap = static_cast<int>(points_.size());
  const int ccap = static_cast<int>(contours_.size());
  std::ptrdiff_t off_fl[4], off_fr[4], off_step[4];
  for (int d = 0; d < 4; ++d) {
    off_fl[d] = static_cast<std::ptrdiff_t>(kFLy[d]) * stride_ + kFLx[d];
    off_fr[d] = static_cast<std::ptrdiff_t>(kFRy[d]) * stride_ + kFRx[d];
    off_step[d] = static_cast<std::ptrdiff_t>(kStepY[d]) * stride_ + kStepX[d];
  }
  for (int v = 0; v < height_; ++v) {
    const std::uint8_t* row = &code_[static_cast<std::size_t>(v + 1) * stride_ + 1];
    const std::uint8_t* up = row - stride_;
    for (int u = row_lo_[v]; u < row_hi_[v]; ++u) {
      if (row[u] != kWhite || up[u] == kWhite || visited_[static_cast<std::size_t>(v) * width_ + u]) continue;
      if (n_contours_ >= ccap) {
        stats_.overflow_contours = true;
        return;
      }
      // Follow the crack boundary with white on the right; a white pixel diagonal to the path joins
      // (8-connected white), so thin diagonal lines stay one region.
      const int begin = n_points_;
      int i = u, j = v, d = 0;
      std::size_t at = static_cast<std::size_t>(j + 1) * stride_ + (i + 1);  // pixel (i, j) in code_
      bool full = false;
      while (true) {
        if (n_points_ >= cap) {
          full = true;
          break;
        }
        points_[n_points_++] = Point{static_cast<std::int16_t>(2 * i + kMidX[d]),
                                     static_cast<std::int16_t>(2 * j + kMidY[d]), static_cast<std::uint8_t>(d),
                                     code_[at + off_fl[d]]};
        if (d == 0) visited_[static_cast<std::size_t>(j) * width_ + i] = 1;
        i += kStepX[d];
        j += kStepY[d];
        at += off_step[d];
        d = code_[at + off_fl[d]] == kWhite ? (d + 3) & 3 : code_[at + off_fr[d]] == kWhite ? d : (d + 1) & 3;
        if (i == u && j == v && d == 0) break;
      }
      if (full) {
        n_points_ = begin;
        stats_.overflow_points = true;
        return;
      }
      const int n = n_points_ - begin;
      if (n < p_.min_contour_edges) {
        n_points_ = begin;
        continue;
      }
      contours_[n_contours_++] = Contour{begin, n};
    }
  }
}

bool LineDetector::in_box(double u, double v) const { return inside_any(occ_, n_occ_, u, v, 0.5); }
void LineDetector::measure_sides(Piece& pc) const {
  // Samples beyond the outer border. Walking outwards (a white pixel of the border's jitter and unknown
  // mixed pixels at a thin line's edge are passed over), the first pixel that decides must be green and
  // so must the green_run_px - 1 pixels after it: carpet, not a speckle of green in a white-and-green mess
  // (or, inside a robot's box, two carpet pixels and then the robot's white: a leg beside the line).
  const double len = pc.s1 - pc.s0;
  const int ns = std::max(1, std::min(32, static_cast<int>(len)));
  constexpr int kHidden = 5;  // a verdict: the carpet is hidden by something standing beside the line
  int green = 0, voids = 0, hidden = 0;
  for (int k = 0; k < ns; ++k) {
    const double s = pc.s0 + (k + 0.5) * len / ns;
    const double bx = pc.cx + s * pc.tx, by = pc.cy + s * pc.ty;
    int verdict = kOther;
    for (double o = 0.7; o <= p_.green_search_px + 1e-9; o += 1.0) {
      const std::uint8_t c = code_at(bx + o * pc.nx, by + o * pc.ny);
      if (c == kUnknown || (c == kWhite && o < 2.0)) continue;
      if (c == kGreen) {
        verdict = kGreen;
        for (int r = 1; r < p_.green_run_px && verdict == kGreen; ++r) {
          const double qx = bx + (o + r) * pc.nx, qy = by + (o + r) * pc.ny;
          const std::uint8_t c2 = code_at(qx, qy);
          if (c2 == kGreen || c2 == kVoid) continue;
          // Two carpet pixels and then a robot's white, in its box: the carpet runs up to a leg standing
          // beside the line (a line seen between legs), not into more white of a white object.
          if (r >= 2 && c2 == kWhite && in_box(qx, qy)) break;
          if (r >= 2 && c2 == kOther) break;  // ...or up to the ball or a robot's colours standing beside it
          verdict = kOther;
        }
      } else if (c == kVoid) {
        verdict = kVoid;
      } else if (c == kOther) {
        verdict = kHidden;  // the ball or a robot's colours stand beside the line: its carpet is hidden
      }
      break;
    }
    if (verdict == kGreen) ++green;
    if (verdict == kVoid) ++voids;
    if (verdict == kHidden) ++hidden;
  }
  pc.voidf = static_cast<float>(voids) / static_cast<float>(ns);
  // Hidden samples are not judged (as the merged lines' check does, step 7), unless they are most of the
  // border: then there is nothing to judge it by, and they count against it.
  const int judged = 2 * hidden <= ns - voids ? ns - voids - hidden : ns - voids;
  pc.green = judged > 0 ? static_cast<float>(green) / static_cast<float>(judged) : 0.f;
}

void LineDetector::split_contour(int ci, const Camera& cam) {
  const Contour& C = contours_[ci];
  const int n = C.n;
  Point* P = &points_[C.begin];
  // Initial split of the closed contour at its leftmost point and the point farthest from it. The
  // contour is rotated to start at the leftmost point, so that index ranges need no wrapping.
  {
    int lm = 0;
    for (int k = 1; k < n; ++k)
      if (P[k].x2 < P[lm].x2 || (P[k].x2 == P[lm].x2 && P[k].y2 < P[lm].y2)) lm = k;
    std::rotate(P, P + lm, P + n);
  }
  const int ia = 0;
  int ib = ia;
  long best = -1;
  for (int k = 0; k < n; ++k) {
    const long dx = P[k].x2 - P[ia].x2, dy = P[k].y2 - P[ia].y2;
    if (dx * dx + dy * dy > best) {
      best = dx * dx + dy * dy;
      ib = k;
    }
  }
  std::uint8_t* mark = &vmark_[C.begin];
  std::memset(mark, 0, static_cast<std::size_t>(n));
  mark[ia] = 1;
  mark[ib] = 1;
  auto at = [P, n](int k) -> const Point& { return P[k < n ? k : k - n]; };
  // Recursive splitting (Douglas-Peucker) with an explicit stack of unwrapped index ranges.
  const double tol2x = 2.0 * p_.split_tolerance_px;  // tolerance in doubled coordinates
  int sp = 0;
  stack_[sp++] = ia;
  stack_[sp++] = ib;
  stack_[sp++] = ib;
  stack_[sp++] = ia + n;
  const int scap = static_cast<int>(stack_.size()) - 4;
  while (sp > 0) {
    const int e = stack_[--sp], s = stack_[--sp];
    if (e - s < 2) continue;
    const Point& A = at(s);
    const Point& B = at(e);
    const int dx = B.x2 - A.x2, dy = B.y2 - A.y2;
    // Compare |cross| against tol * |AB| in integers of the doubled coordinates.
    long dmax = -1;
    int kmax = -1;
    if (dx != 0 || dy != 0) {
      for (int k = s + 1; k < e; ++k) {
        const Point& Q = P[k];
        const long cr = std::labs(static_cast<long>(Q.x2 - A.x2) * dy - static_cast<long>(Q.y2 - A.y2) * dx);
        if (cr > dmax) {
          dmax = cr;
          kmax = k;
        }
      }
    } else {
      for (int k = s + 1; k < e; ++k) {
        const long qx = P[k].x2 - A.x2, qy = P[k].y2 - A.y2;
        if (qx * qx + qy * qy > dmax) {
          dmax = qx * qx + qy * qy;
          kmax = k;
        }
      }
    }
    const double L = len2(dx, dy);
    const bool split = L > 0 ? static_cast<double>(dmax) > tol2x * L : static_cast<double>(dmax) > tol2x * tol2x;
    if (split && kmax > s && sp < scap) {
      mark[kmax] = 1;
      stack_[sp++] = s;
      stack_[sp++] = kmax;
      stack_[sp++] = kmax;
      stack_[sp++] = e;
    }
  }
  // Walk the polygon's edges from ia, merging neighbours that one straight line fits.
  const int first_piece = n_pieces_;
  const int pcap = static_cast<int>(pieces_.size());
  const double cos_merge = std::cos(p_.merge_angle_deg * kDeg);
  Sums cur;
  int cur0 = ia;
  double cdx = 0, cdy = 0;  // direction of the current run (first to last point)
  bool have = false;
  auto emit = [&](int i0, int i1, const Sums& s) {
    if (n_pieces_ >= pcap) {
      stats_.overflow_pieces = true;
      return;
    }
    Piece& pc = pieces_[n_pieces_];
    pc.contour = ci;
    pc.i0 = i0;
    pc.i1 = i1;
    double mx, my, tx, ty, rms;
    fit_line(s, &mx, &my, &tx, &ty, &rms);
    const Point& A = at(i0);
    const Point& B = at(i1);
    const double ax = 0.5 * A.x2, ay = 0.5 * A.y2, bx = 0.5 * B.x2, by = 0.5 * B.y2;
    if ((bx - ax) * tx + (by - ay) * ty < 0) {
      tx = -tx;
      ty = -ty;
    }
    pc.cx = mx;
    pc.cy = my;
    pc.tx = tx;
    pc.ty = ty;
    pc.nx = ty;
    pc.ny = -tx;
    pc.c = pc.nx * mx + pc.ny * my;
    pc.s0 = (ax - mx) * tx + (ay - my) * ty;
    pc.s1 = (bx - mx) * tx + (by - my) * ty;
    pc.rms = rms;
    pc.kind = (pc.s1 - pc.s0 >= p_.min_piece_px) ? 0 : 3;
    measure_sides(pc);
    if (pc.voidf >= 0.5f) pc.kind = 2;
    pvalid_[n_pieces_] = 0;
    ++n_pieces_;
  };
  int k = ia;
  const int end = ia + n;
  while (k < end) {
    int k2 = k + 1;
    while (k2 < end && !mark[k2]) ++k2;
    // The polygon edge [k, k2].
    Sums s;
    for (int q = k; q <= k2; ++q) s.add(0.5 * at(q).x2, 0.5 * at(q).y2);
    const double ex = at(k2).x2 - at(k).x2, ey = at(k2).y2 - at(k).y2;
    const double el = len2(ex, ey);
    bool merged = false;
    if (have && el > 1e-9) {
      const double cl = len2(cdx, cdy);
      const double cosang = cl > 1e-9 ? (cdx * ex + cdy * ey) / (cl * el) : -1;
      if (cosang >= cos_merge) {
        Sums m = cur;
        m.add(s);
        double mx, my, tx, ty, rms;
        fit_line(m, &mx, &my, &tx, &ty, &rms);
        if (rms <= p_.merge_rms_px) {
          cur = m;
          cdx = at(k2).x2 - at(cur0).x2;
          cdy = at(k2).y2 - at(cur0).y2;
          merged = true;
        }
      }
    }
    if (!merged) {
      if (have) emit(cur0, k, cur);
      cur = s;
      cur0 = k;
      cdx = ex;
      cdy = ey;
      have = true;
    }
    k = k2;
  }
  if (have) emit(cur0, end, cur);
  // The last piece may continue into the first one around the start point.
  if (n_pieces_ - first_piece >= 2) {
    Piece& F = pieces_[first_piece];
    Piece& Lp = pieces_[n_pieces_ - 1];
    if (F.tx * Lp.tx + F.ty * Lp.ty >= cos_merge) {
      Sums m;
      for (int q = Lp.i0; q <= F.i1 + n; ++q) m.add(0.5 * P[q % n].x2, 0.5 * P[q % n].y2);  // wraps twice
      double mx, my, tx, ty, rms;
      fit_line(m, &mx, &my, &tx, &ty, &rms);
      if (rms <= p_.merge_rms_px) {
        const int i0 = Lp.i0, i1 = F.i1 + n;
        // Drop both and emit the joined piece in the first one's place.
        n_pieces_ -= 1;
        const int keep = n_pieces_;
        for (int q = first_piece; q + 1 < keep; ++q) pieces_[q] = pieces_[q + 1];
        n_pieces_ = keep - 1;
        emit(i0, i1, m);
      }
    }
  }
  find_arcs(ci, first_piece, cam);
}

void LineDetector::find_arcs(int ci, int first_piece, const Camera& cam) {
  const int m = n_pieces_ - first_piece;
  if (m < 2) return;
  const Contour& C = contours_[ci];
  const int n = C.n;
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm;
  const double rmin = (R - hw) * (1 - p_.circle_radius_tol), rmax = (R + hw) * (1 + p_.circle_radius_tol);
  const double maxr2 = p_.max_range_mm * p_.max_range_mm;
  // Ground ends of each piece.
  for (int q = 0; q < m; ++q) {
    const Piece& pc = pieces_[first_piece + q];
    double* g = &pgeo_[static_cast<std::size_t>(first_piece + q) * 4];
    const Point& A = pt(C, pc.i0);
    const Point& B = pt(C, pc.i1);
    bool ok = pc.kind != 2 && ground(cam, 0.5 * A.x2, 0.5 * A.y2, &g[0], &g[1]) &&
              ground(cam, 0.5 * B.x2, 0.5 * B.y2, &g[2], &g[3]);
    ok = ok && g[0] * g[0] + g[1] * g[1] < maxr2 && g[2] * g[2] + g[3] * g[3] < maxr2;
    pvalid_[first_piece + q] = ok ? 1 : 0;
  }
  // Turn on the ground at the junction after piece q (0 when the junction cannot be judged).
  auto gturn = [&](int q) -> double {
    const int a = first_piece + q, b = first_piece + (q + 1) % m;
    if (!pvalid_[a] || !pvalid_[b]) return 0;
    const double* ga = &pgeo_[static_cast<std::size_t>(a) * 4];
    const double* gb = &pgeo_[static_cast<std::size_t>(b) * 4];
    return angle_between(ga[2] - ga[0], ga[3] - ga[1], gb[2] - gb[0], gb[3] - gb[1]);
  };
  const double smooth_max = 50 * kDeg, smooth_min = 1 * kDeg;
  auto smooth = [&](double t) { return std::fabs(t) < smooth_max && std::fabs(t) > smooth_min; };
  // Start after a junction that is not smooth (else the contour is one closed run).
  int start = -1;
  for (int q = 0; q < m; ++q)
    if (!smooth(gturn(q))) {
      start = (q + 1) % m;
      break;
    }
  const bool closed = start < 0;
  if (closed) start = 0;
  int q = 0;
  while (q < m) {
    // A run of pieces joined by smooth junctions turning the same way.
    const int r0 = q;
    double sign = 0;
    while (q + 1 < m) {
      const double t = gturn((start + q) % m);
      if (!smooth(t)) break;
      if (sign != 0 && (t > 0) != (sign > 0)) break;
      sign = t;
      ++q;
    }
    const int r1 = q;  // run is pieces start+r0 .. start+r1
    ++q;
    if (r1 - r0 < 1) continue;
    const int pa = first_piece + (start + r0) % m, pb = first_piece + (start + r1) % m;
    int i0 = pieces_[pa].i0, i1 = pieces_[pb].i1;
    while (i1 <= i0) i1 += n;
    // Circle fit (algebraic, Kasa) on the ground, points centred for conditioning.
    const int cnt = i1 - i0 + 1;
    const int step = std::max(1, cnt / 96);
    double ox = 0, oy = 0;
    {
      const double* ga = &pgeo_[static_cast<std::size_t>(pa) * 4];
      ox = ga[0];
      oy = ga[1];
    }
    double sxx = 0, sxy = 0, syy = 0, sx = 0, sy = 0, sn = 0, sxz = 0, syz = 0, sz = 0;
    for (int k = i0; k <= i1; k += step) {
      const Point& Q = pt(C, k);
      double x, y;
      if (!ground(cam, 0.5 * Q.x2, 0.5 * Q.y2, &x, &y) || x * x + y * y > maxr2) continue;
      x -= ox;
      y -= oy;
      const double z = x * x + y * y;
      sxx += x * x;
      sxy += x * y;
      syy += y * y;
      sx += x;
      sy += y;
      sn += 1;
      sxz += x * z;
      syz += y * z;
      sz += z;
    }
    if (sn < 6) continue;
    // Solve [sxx sxy sx; sxy syy sy; sx sy sn] [D E F]' = -[sxz syz sz]'.
    const double a11 = sxx, a12 = sxy, a13 = sx, a22 = syy, a23 = sy, a33 = sn;
    const double det = a11 * (a22 * a33 - a23 * a23) - a12 * (a12 * a33 - a23 * a13) + a13 * (a12 * a23 - a22 * a13);
    if (std::fabs(det) < 1e-12) continue;
    const double b1 = -sxz, b2 = -syz, b3 = -sz;
    const double D = (b1 * (a22 * a33 - a23 * a23) - a12 * (b2 * a33 - a23 * b3) + a13 * (b2 * a23 - a22 * b3)) / det;
    const double E = (a11 * (b2 * a33 - a23 * b3) - b1 * (a12 * a33 - a23 * a13) + a13 * (a12 * b3 - b2 * a13)) / det;
    const double F = (a11 * (a22 * b3 - b2 * a23) - a12 * (a12 * b3 - b2 * a13) + b1 * (a12 * a23 - a22 * a13)) / det;
    const double gx = -D / 2, gy = -E / 2, r2 = gx * gx + gy * gy - F;
    if (r2 <= 0) continue;
    const double r = std::sqrt(r2);
    if (r < rmin || r > rmax) continue;
    double ss = 0, sc = 0;
    double e1x = 0, e1y = 0, e2x = 0, e2y = 0;
    bool have1 = false;
    for (int k = i0; k <= i1; k += step) {
      const Point& Q = pt(C, k);
      double x, y;
      if (!ground(cam, 0.5 * Q.x2, 0.5 * Q.y2, &x, &y) || x * x + y * y > maxr2) continue;
      const double dr = len2(x - ox - gx, y - oy - gy) - r;
      ss += dr * dr;
      sc += 1;
      if (!have1) {
        e1x = x;
        e1y = y;
        have1 = true;
      }
      e2x = x;
      e2y = y;
    }
    const double rms = std::sqrt(ss / std::max(sc, 1.0));
    if (rms > 0.12 * r) continue;
    {
      // An arc, not a straight border: a line fits the ground points much worse than the circle, and
      // the run bends visibly in the image (over 1.5 px from the chord of its ends).
      Sums gs;
      gs.n = sn;
      gs.sx = sx;
      gs.sy = sy;
      gs.sxx = sxx;
      gs.sxy = sxy;
      gs.syy = syy;
      double lmx, lmy, ltx, lty, lrms;
      fit_line(gs, &lmx, &lmy, &ltx, &lty, &lrms);
      if (lrms < 2.5 * rms) continue;
      const Point& A0 = pt(C, i0);
      const Point& A1 = pt(C, i1);
      const double cx0 = 0.5 * A0.x2, cy0 = 0.5 * A0.y2, cdx = 0.5 * (A1.x2 - A0.x2), cdy = 0.5 * (A1.y2 - A0.y2);
      const double cl = std::max(len2(cdx, cdy), 1e-9);
      double sag = 0;
      for (int k = i0; k <= i1; k += step) {
        const Point& Q = pt(C, k);
        sag = std::max(sag, std::fabs((0.5 * Q.x2 - cx0) * cdy - (0.5 * Q.y2 - cy0) * cdx) / cl);
      }
      if (sag < 1.5) continue;
    }
    const double cxg = gx + ox, cyg = gy + oy;
    const double span = std::fabs(angle_between(e1x - cxg, e1y - cyg, e2x - cxg, e2y - cyg));
    if (span < 40 * kDeg && !closed) continue;
    // Which side is white: the centre lies on the white side of the outer border only.
    const Piece& mid = pieces_[first_piece + (start + (r0 + r1) / 2) % m];
    double wx, wy, mx2, my2;
    const double pmx = mid.cx, pmy = mid.cy;
    bool inner = false;
    if (ground(cam, pmx, pmy, &mx2, &my2) && ground(cam, pmx - 2 * mid.nx, pmy - 2 * mid.ny, &wx, &wy))
      inner = (wx - mx2) * (cxg - mx2) + (wy - my2) * (cyg - my2) < 0;
    if (n_arcs_ >= static_cast<int>(arcs_.size())) {
      stats_.overflow_arcs = true;
      return;
    }
    Arc& A = arcs_[n_arcs_++];
    A.contour = ci;
    A.i0 = i0;
    A.i1 = i1;
    A.gx = cxg;
    A.gy = cyg;
    A.r = r;
    A.rms = rms;
    A.inner = inner;
    A.e1[0] = e1x;
    A.e1[1] = e1y;
    A.e2[0] = e2x;
    A.e2[1] = e2y;
    // Apex: the arc point farthest from the chord of its ends.
    double ux = e2x - e1x, uy = e2y - e1y;
    const double ul = std::max(len2(ux, uy), 1e-9);
    ux /= ul;
    uy /= ul;
    double best = -1;
    A.apex[0] = e1x;
    A.apex[1] = e1y;
    for (int k = i0; k <= i1; k += step) {
      const Point& Q = pt(C, k);
      double x, y;
      if (!ground(cam, 0.5 * Q.x2, 0.5 * Q.y2, &x, &y)) continue;
      const double dd = std::fabs((x - e1x) * uy - (y - e1y) * ux);
      if (dd > best) {
        best = dd;
        A.apex[0] = x;
        A.apex[1] = y;
      }
    }
    // Closed ends: the pieces either side are straight and meet the arc at a sharp ground corner.
    A.closed_ends = false;
    if (!closed && m >= 3) {
      const int before = (start + r0 - 1 + m) % m, after = (start + r1 + 1) % m;
      const Piece& Pb = pieces_[first_piece + before];
      const Piece& Pa = pieces_[first_piece + after];
      const double t0 = std::fabs(gturn(before)), t1 = std::fabs(gturn((start + r1) % m));
      A.closed_ends = Pb.kind == 0 && Pa.kind == 0 && t0 > 50 * kDeg && t0 < 135 * kDeg && t1 > 50 * kDeg &&
                      t1 < 135 * kDeg;
    }
    for (int k = r0; k <= r1; ++k) pieces_[first_piece + (start + k) % m].kind = 1;
    ++stats_.arcs;
  }
}

}  // namespace cmdash
