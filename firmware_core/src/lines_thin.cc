// Step 6: thin lines from the Y channel's ridge across them (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

bool LineDetector::ridge_near(double u, double v) const {
  if (luma_ == nullptr) return false;
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  for (int yy = std::max(y - 1, 0); yy <= std::min(y + 1, height_ - 1); ++yy)
    for (int xx = std::max(x - 1, 0); xx <= std::min(x + 1, width_ - 1); ++xx)
      if (ridge_[static_cast<std::size_t>(yy) * width_ + xx]) return true;
  return false;
}

void LineDetector::thin_candidates(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // A line 1-2 px wide or less: the class map shows it broken or not at all (its pixels are mixed), but
  // the Y channel shows a ridge. Along every column (and row), a ridge sample is a local maximum of Y
  // standing out of the carpet's noise, with green (or unknown) carpet thin_background_px either side;
  // its integrated excess over the brighter side is the white-green contrast times the line's width along
  // the scan. Samples link across neighbouring scanlines into chains, split where they bend; a straight
  // run whose mean excess matches the line width projected there (between thin_excess_lo and _hi times)
  // is a line candidate, merged with the border pairs' candidates in build_lines.
  if (luma_ == nullptr || p_.thin_lines == 0) return;
  const ImageView& Y = *luma_;
  const int ch = Y.channels;
  std::memset(ridge_.data(), 0, ridge_.size());
  // One pass over the ground: Y laid out by rows and by columns (so that both scans below read memory in
  // order), each column's ground rows, the carpet's mean and noise (the mean absolute difference of
  // vertically adjacent green pixels, 2 sigma / sqrt(pi) for Gaussian noise), and the white pixels'
  // brightness (above the horizon white also labels walls and barriers, dim and unlit).
  std::uint8_t* yrows = &tplane_[0];
  long sg = 0, sd = 0;  // integer sums (exact, as the doubles they replace were; cheaper per pixel)
  long ng = 0, nd = 0;
  int hist_all[256] = {0}, hist_rob[256] = {0};
  long nall = 0, nrob = 0;
  for (int v = 0; v < height_; ++v) {
    const std::uint8_t* cr = &code_[static_cast<std::size_t>(v + 1) * stride_ + 1];
    const std::uint8_t* yr = Y.row(v);
    const std::uint8_t* yn = v + 1 < height_ ? Y.row(v + 1) : yr;
    std::uint8_t* yrow = yrows + static_cast<std::size_t>(v) * width_;
    const int lo = row_lo_[v], hi = row_hi_[v];
    if (ch == 1) {
      std::memcpy(yrow + lo, yr + lo, static_cast<std::size_t>(std::max(hi - lo, 0)));
    } else {
      for (int u = lo; u < hi; ++u) yrow[u] = yr[u * ch];
    }
    // The statistics from every other row (plenty of pixels; half the time).
    for (int u = lo; u < hi && (v & 1) == 0; ++u) {
      const std::uint8_t yy = yrow[u];
      if (cr[u] == kGreen) {
        sg += yy;
        ++ng;
        if (cr[u + stride_] == kGreen) {
          sd += std::abs(static_cast<int>(yy) - static_cast<int>(yn[u * ch]));
          ++nd;
        }
      } else if (cr[u] == kWhite) {
        if (inside_any(occluders, n_occluders, u, v)) {  // a robot's white, often in its own shade, is no paint
          ++hist_rob[yy];
          ++nrob;
          continue;
        }
        ++hist_all[yy];
        ++nall;
      }
    }
  }
  // The paint's brightness: the middle of the lines the border pairs found at least 2.5 px wide (pure
  // paint there), outside the robots' boxes. White also labels walls, barriers and robots, dim or shaded: without a wide line, the
  // brightest tenth of the ground's white pixels.
  int hline[256] = {0};
  long nl = 0;
  for (int i = 0; i < n_cands_; ++i) {
    const Cand& X = cands_[i];
    if (X.width < 2.5) continue;
    for (int k = 0; k < 8; ++k) {
      const double sk = X.s0 + (k + 0.5) * (X.s1 - X.s0) / 8;
      const double px = sk * X.tx + X.c * X.nx, py = sk * X.ty + X.c * X.ny;
      const int xi = static_cast<int>(std::lround(px)), yi = static_cast<int>(std::lround(py));
      if (xi < 0 || yi < 0 || xi >= width_ || yi >= height_ || code_at(px, py) != kWhite) continue;
      // Not on a robot: its white body and legs in their own shade are no paint.
      if (inside_any(occluders, n_occluders, xi, yi)) continue;
      ++hline[Y.row(yi)[xi * ch]];
      ++nl;
    }
  }
  // Last resort, when the ground shows no white but the robots': the brightest twentieth of theirs (the
  // lit tops of their white parts; their shaded undersides are as dark as the carpet).
  const int src = nl >= 8 ? 0 : nall >= 8 ? 1 : 2;
  const int* hw = src == 0 ? hline : src == 1 ? hist_all : hist_rob;
  const long nh = src == 0 ? nl : src == 1 ? nall : nrob;
  if (nh < 8 || ng < 8 || nd < 8) return;
  long acc = 0;
  int yw = 255;
  const int frac = src == 0 ? 2 : src == 1 ? 10 : 20;
  for (int k = 255; k >= 0; --k) {
    acc += hw[k];
    if (frac * acc >= nh) {
      yw = k;
      break;
    }
  }
  const double C = yw - static_cast<double>(sg) / static_cast<double>(ng);
  const double sigma = static_cast<double>(sd) / static_cast<double>(nd) * 0.8862;
  stats_.thin_contrast = static_cast<float>(C);
  stats_.thin_noise = static_cast<float>(sigma);
  if (C < 4.0 * sigma || C < 4.0) return;  // white hardly brighter than the noise: no width to measure
  const int cap = static_cast<int>(chains_.size());
  const int scap = static_cast<int>(tnext_.size());
  int n_chains = 0, n_samples = 0;
  // The peak is measured against the brighter of two noisy background samples.
  const double min_peak = std::max(p_.thin_min_peak * C, p_.thin_noise_k * 1.4142 * sigma);
  const double min_excess = std::max(p_.thin_min_excess * C, min_peak);
  const int min_peak_i = static_cast<int>(std::ceil(min_peak));
  const double max_excess = (p_.thin_max_width_px + 1.0) * C;
  auto carpet = [](std::uint8_t c) { return c == kGreen || c == kUnknown; };
  // Background samples B px either side of the peak: clear of a line up to about 2 (B - 1) px wide.
  const int B = std::clamp(p_.thin_background_px, 2, 4);
  // Column peaks, found row by row so that memory is read in order: for each column, the rows of its
  // peaks, increasing. Rows out of the ground hold stale Y; their codes (void) reject what they flag.
  const int H = height_, W = width_;
  for (int u = 0; u < W; ++u) col_n_[u] = 0;
  for (int v = B; v < H - B; ++v) {
    const std::uint8_t* r0 = yrows + static_cast<std::size_t>(v) * W;
    const std::uint8_t* rm1 = r0 - W;
    const std::uint8_t* rp1 = r0 + W;
    const std::uint8_t* rmb = r0 - static_cast<std::ptrdiff_t>(B) * W;
    const std::uint8_t* rpb = r0 + static_cast<std::ptrdiff_t>(B) * W;
    const int lo = row_lo_[v], hi = row_hi_[v];
    std::uint8_t* flag = &tflag_[0];
    for (int u = lo; u < hi; ++u) {
      const int y0 = r0[u];
      const int bgm = std::max(rmb[u], rpb[u]);
      flag[u] = static_cast<std::uint8_t>((y0 >= rm1[u]) & (y0 > rp1[u]) & (y0 - bgm >= min_peak_i));
    }
    for (int u = lo; u < hi; ++u) {
      if (!flag[u]) {
        std::uint64_t word;
        while (u + 8 < hi && (std::memcpy(&word, flag + u, 8), word == 0)) u += 8;
        if (!flag[u]) continue;
      }
      colpk_[static_cast<std::size_t>(u) * H + col_n_[u]++] = static_cast<std::int16_t>(v);
    }
  }
  // One peak at (scanline a, position b): checked, then linked to a chain.
  const int gap = std::clamp(p_.thin_max_gap, 0, kMaxChainGap), rows = gap + 2;  // slot_ rows in use
  auto peak = [&](int scan, int a, int b, int nb, const std::uint8_t* yp, std::ptrdiff_t ystep) {
    const std::ptrdiff_t cstep = scan == 0 ? stride_ : 1;
    const int bg = std::max(yp[-B * ystep], yp[B * ystep]);
    const int x = scan == 0 ? a : b, y = scan == 0 ? b : a;
    const std::uint8_t* cp = &code_[static_cast<std::size_t>(y + 1) * stride_ + (x + 1)];
    const std::uint8_t c0 = *cp;
    if (c0 != kWhite && !carpet(c0)) return;
    if (!carpet(cp[-B * cstep]) || !carpet(cp[B * cstep])) return;
    bool clear = true;
    for (int k = 1; k < B && clear; ++k)
      clear = cp[-k * cstep] != kOther && cp[k * cstep] != kOther && cp[-k * cstep] != kVoid &&
              cp[k * cstep] != kVoid;
    if (!clear) return;
    double e = 0, m = 0;
    for (int k = 1 - B; k < B; ++k) {
      const double ek = std::max(0, yp[k * ystep] - bg);
      e += ek;
      m += k * ek;
    }
    if (e < min_excess || e > max_excess) return;
    const double c = b + m / e;
    ridge_[static_cast<std::size_t>(y) * width_ + x] = 1;
    ++stats_.thin_ridges;
    // Chains that had a sample within 2 px of this one on the previous gap + 1 scanlines.
    int best = -1;
    double bestd = 1.0;
    const int bc = static_cast<int>(std::lround(c));
    for (int back = 1; back <= gap + 1 && a - back >= 0; ++back) {
      const int* row = &slot_[static_cast<std::size_t>((a - back) % rows) * 2 * (nb + 1)];
      for (int pb = std::max(bc - 2, 0); pb <= std::min(bc + 2, nb - 1); ++pb) {
        if (row[2 * pb + 1] != a - back) continue;
        const int ki = row[2 * pb];
        const Chain& K = chains_[ki];
        if (K.last_a == a) continue;
        const double slope =
            K.last_a > K.first_a ? (K.last_c - K.first_c) / static_cast<double>(K.last_a - K.first_a) : 0.0;
        const double d = std::fabs(c - (K.last_c + slope * (a - K.last_a)));
        if (d <= bestd) {
          bestd = d;
          best = ki;
        }
      }
    }
    if (best < 0) {
      if (n_chains >= cap) {
        stats_.overflow_pieces = true;
        return;
      }
      best = n_chains++;
      Chain& K = chains_[best];
      K = Chain{0, -1, -1, a, a, static_cast<float>(c), static_cast<float>(c), static_cast<std::uint8_t>(scan)};
    }
    {
      int* cell = &slot_[static_cast<std::size_t>(a % rows) * 2 * (nb + 1) + 2 * std::clamp(bc, 0, nb - 1)];
      cell[0] = best;
      cell[1] = a;
    }
    if (n_samples >= scap) {
      stats_.overflow_points = true;
      return;
    }
    Chain& K = chains_[best];
    const int si = n_samples++;
    tsamp_[3 * si] = static_cast<float>(scan == 0 ? a : c);
    tsamp_[3 * si + 1] = static_cast<float>(scan == 0 ? c : a);
    tsamp_[3 * si + 2] = static_cast<float>(e);
    tnext_[si] = -1;
    if (K.n == 0)
      K.head = si;
    else
      tnext_[K.tail] = si;
    K.tail = si;
    K.n += 1;
    K.last_a = a;
    K.last_c = static_cast<float>(c);
  };
  for (int scan = 0; scan < 2; ++scan) {
    const int na = scan == 0 ? W : H, nb = scan == 0 ? H : W;
    // A chain survives thin_max_gap scanlines without a sample (noise; a far line seen or rendered as
    // dashes of whole pixels); then it ends. slot_ holds (chain, scanline) pairs, so that stale
    // entries need no clearing.
    std::fill(slot_.begin(), slot_.end(), -8);
    for (int a = 0; a < na; ++a) {
      if (scan == 0) {
        const std::int16_t* pk = &colpk_[static_cast<std::size_t>(a) * H];
        for (int j = 0; j < col_n_[a]; ++j) peak(0, a, pk[j], nb, yrows + static_cast<std::size_t>(pk[j]) * W + a, W);
        continue;
      }
      const std::uint8_t* ys = yrows + static_cast<std::size_t>(a) * W;
      // The row's ground, B px in from its ends (the background samples are ground too).
      const int blo = row_lo_[a] + B, bhi = row_hi_[a] - B;
      // Peaks first, without branches (most of the carpet is noise; the compiler vectorises this).
      std::uint8_t* flag = &tflag_[0];
      for (int b = blo; b < bhi; ++b) {
        const int y0 = ys[b];
        const int bgm = std::max(ys[b - B], ys[b + B]);
        flag[b] = static_cast<std::uint8_t>((y0 >= ys[b - 1]) & (y0 > ys[b + 1]) & (y0 - bgm >= min_peak_i));
      }
      for (int b = blo; b < bhi; ++b) {
        if (!flag[b]) {
          // Skip runs of no peak a word at a time.
          std::uint64_t word;
          while (b + 8 < bhi && (std::memcpy(&word, flag + b, 8), word == 0)) b += 8;
          if (!flag[b]) continue;
        }
        peak(1, a, b, nb, ys + b, 1);
      }
    }
  }
  stats_.thin_chains = n_chains;
  float* q = tpts_.data();
  for (int i = 0; i < n_chains; ++i) {
    const Chain& K = chains_[i];
    if (K.n < p_.thin_min_samples) continue;
    // The chain's samples in order; split where they stray from the chord (a corner, a curve).
    int m = 0;
    for (int si = K.head; si >= 0 && m < static_cast<int>(tpts_.size()) / 3; si = tnext_[si], ++m)
      for (int k = 0; k < 3; ++k) q[3 * m + k] = tsamp_[3 * si + k];
    int sp = 0;
    stack_[sp++] = 0;
    stack_[sp++] = m - 1;
    while (sp >= 2) {
      const int j1 = stack_[--sp], j0 = stack_[--sp];
      if (j1 - j0 + 1 < p_.thin_min_samples) continue;
      const double dx = q[3 * j1] - q[3 * j0], dy = q[3 * j1 + 1] - q[3 * j0 + 1];
      const double dl = std::max(len2(dx, dy), 1e-9);
      double dmax = 0;
      int jm = -1;
      for (int j = j0 + 1; j < j1; ++j) {
        const double dd = std::fabs((q[3 * j] - q[3 * j0]) * dy - (q[3 * j + 1] - q[3 * j0 + 1]) * dx) / dl;
        if (dd > dmax) {
          dmax = dd;
          jm = j;
        }
      }
      if (dmax > p_.split_tolerance_px && jm > 0 && sp + 4 <= static_cast<int>(stack_.size())) {
        stack_[sp++] = j0;
        stack_[sp++] = jm;
        stack_[sp++] = jm;
        stack_[sp++] = j1;
        continue;
      }
      if (!thin_segment(cam, C, q + 3 * j0, j1 - j0 + 1, K.scan)) break;
    }
  }
}

bool LineDetector::seen_wide(const Camera& cam, double nx, double ny, double c, double s, double* w) const {
  const double tx = -ny, ty = nx;
  return projected_line_width(cam, s * tx + c * nx, s * ty + c * ny, tx, ty, paint_mm_, w) &&
         *w >= p_.thin_min_width_px;
}

double LineDetector::wide_to(const Camera& cam, double nx, double ny, double c, double lo, double hi,
                             int iterations) const {
  for (int it = 0; it < iterations; ++it) {
    const double mid = 0.5 * (lo + hi);
    double w;
    (seen_wide(cam, nx, ny, c, mid, &w) ? lo : hi) = mid;
  }
  return lo;
}

bool LineDetector::thin_segment(const Camera& cam, double C, const float* q, int n, int scan) {
  // One straight run of ridge samples (x, y, excess) -> a line candidate, when it is solid, straight, and
  // as bright as a painted line of the projected width. False when the candidates are full.
  auto reject = [this](int why) {
    ++stats_.thin_rejected[why];
    return true;
  };
  const int ia = scan == 0 ? 0 : 1;
  const double span = std::fabs(q[3 * (n - 1) + ia] - q[ia]) + 1;
  if (n < 0.7 * span) return reject(0);
  Sums sm;
  double excess = 0;
  for (int j = 0; j < n; ++j) {
    sm.add(q[3 * j], q[3 * j + 1]);
    excess += q[3 * j + 2];
  }
  {
    double mx, my, tx, ty, rms;
    fit_line(sm, &mx, &my, &tx, &ty, &rms);
    if (rms > p_.thin_max_rms_px) return reject(1);
    // Each scan sees the lines that cross it at under 45 degrees or so; the other scan sees the rest.
    const double along = scan == 0 ? std::fabs(tx) : std::fabs(ty);
    const double across = scan == 0 ? std::fabs(ty) : std::fabs(tx);
    if (across > 1.1 * along) return reject(2);
    const double nx = ty, ny = -tx, cc = nx * mx + ny * my;
    // Ends: the first and last samples, half a pixel beyond.
    double s0 = tx * q[0] + ty * q[1], s1 = tx * q[3 * (n - 1)] + ty * q[3 * (n - 1) + 1];
    if (s0 > s1) std::swap(s0, s1);
    s0 -= 0.5;
    s1 += 0.5;
    auto width_at = [&](double sa, double* wa) { return seen_wide(cam, nx, ny, cc, sa, wa); };
    auto visible_to = [&](double lo, double hi, int iterations) { return wide_to(cam, nx, ny, cc, lo, hi, iterations); };
    double smid = tx * mx + ty * my;
    double w;
    if (!width_at(smid, &w)) {
      // The chain runs on past where the line gets too thin to count (its ridge may still show): keep the
      // part from the end that is wide enough, up to where it is not.
      double w0, w1;
      const bool ok0 = width_at(s0, &w0), ok1 = width_at(s1, &w1);
      if (ok0 == ok1) return reject(3);  // neither end (or, oddly, both but not the middle)
      (ok0 ? s1 : s0) = visible_to(ok0 ? s0 : s1, smid, 10);
      smid = 0.5 * (s0 + s1);
      if (!width_at(smid, &w)) return reject(3);
    }
    {
      // Where the line is projected under thin_min_width_px wide it is not seen reliably (the data
      // contract's visibility limit): the ends are clipped there.
      for (int e = 0; e < 2; ++e) {
        double& se = e == 0 ? s0 : s1;
        double we;
        if (!width_at(se, &we)) se = visible_to(smid, se, 8);
      }
    }
    if (s1 - s0 < 0.5 * p_.min_line_px) return reject(4);
    const double wscan = w / std::max(along, 0.3);  // the width along the scan
    if (wscan > p_.thin_max_width_px) return reject(5);
    const double ratio = excess / n / (C * wscan);
    if (ratio < p_.thin_excess_lo) return reject(6);
    if (ratio > p_.thin_excess_hi) return reject(7);
    Cand* L = new_cand(nx, ny, cc, s0, s1);
    if (L == nullptr) return false;
    L->width = excess / n / C * along;
    L->wexp = w;
    L->green[0] = L->green[1] = 1.f;
    L->thin = 1;
    ++stats_.thin_candidates;
  }
  return true;
}

bool LineDetector::ring_partner(const Camera& cam, double gx, double gy, const Cand& X) const {
  // Whether a short, flat-looking thin piece X at ground point (gx, gy) is shown to be part of the centre
  // circle's ring: an arc traced nearby has it on its fitted circle, or the ring's other half is where
  // the camera puts it. Seen from afar the ring is a thin ellipse, its near and far halves two parallel
  // thin curves; with the piece as the far half (centre R nearer along the ray) or the near half (R
  // farther), the other half shows white or ridge samples at half of its judged points (in view, at least
  // 0.5 px wide, not hidden, not on X's own line nor on another line; at least 4 of them). Without such
  // evidence the piece is taken for the field line it looks like.
  const double R = p_.circle_radius_mm;
  // An arc of the ring traced nearby: the piece is on its fitted circle (within a quarter radius).
  for (int a = 0; a < n_arcs_; ++a)
    if (std::fabs(len2(gx - arcs_[a].gx, gy - arcs_[a].gy) - arcs_[a].r) < 0.25 * R) return true;
  const double cxr = cam.T[0][3], cyr = cam.T[1][3];
  double rx = gx - cxr, ry = gy - cyr;
  const double rl = len2(rx, ry);
  if (rl < 1e-6) return true;
  rx /= rl;
  ry /= rl;
  for (int hyp = 0; hyp < 2; ++hyp) {
    const double sgn = hyp == 0 ? -1.0 : 1.0;  // 0: the piece is the far half (centre nearer)
    const double ox = gx + sgn * R * rx, oy = gy + sgn * R * ry;
    int judged = 0, seen = 0;
    int flank_judged[2] = {0, 0}, flank_seen[2] = {0, 0};  // the outer samples either side (k <= -3, k >= 3)
    for (int k = -4; k <= 4; ++k) {
      // The other half: around the direction from the centre back towards the piece's opposite side.
      const double a = std::atan2(sgn * ry, sgn * rx) + k * (kPi / 12);
      const double px = ox + R * std::cos(a), py = oy + R * std::sin(a);
      double u, v;
      if (!project_ground(cam, px, py, &u, &v) || u < 0.5 || v < 0.5 || u > width_ - 1.5 || v > height_ - 1.5)
        continue;
      {
        // Too thin there to be seen (the visibility limit): not judged.
        const double h = 0.5 * paint_mm_;
        double u1, v1, u2, v2;
        if (!project_ground(cam, ox + (R - h) * std::cos(a), oy + (R - h) * std::sin(a), &u1, &v1) ||
            !project_ground(cam, ox + (R + h) * std::cos(a), oy + (R + h) * std::sin(a), &u2, &v2) ||
            len2(u2 - u1, v2 - v1) < p_.thin_min_width_px)
          continue;
      }
      const int xi = static_cast<int>(std::lround(u)), yi = static_cast<int>(std::lround(v));
      bool white = false, other = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = xi + dx, yy = yi + dy;
          if (xx < 0 || yy < 0 || xx >= width_ || yy >= height_) continue;
          const std::uint8_t c = code_at(xx, yy);
          white = white || c == kWhite || ridge_[static_cast<std::size_t>(yy) * width_ + xx] != 0;
          other = other || c == kOther || c == kVoid;
        }
      if (other && !white) continue;  // hidden: not judged
      // White on the piece's own line, where it goes on, or on another line explains nothing.
      if (std::fabs(X.nx * u + X.ny * v - X.c) < std::max(1.5, X.wexp + 1.0)) continue;
      bool explained = false;
      for (int j = 0; j < n_cands_ && !explained; ++j) {
        const Cand& Y = cands_[j];
        if (&Y == &X || !Y.alive) continue;
        const double t = Y.tx * u + Y.ty * v;
        explained = t > Y.s0 - 2.0 && t < Y.s1 + 2.0 &&
                    std::fabs(Y.nx * u + Y.ny * v - Y.c) < std::max(1.5, 0.5 * Y.wexp + 1.0);
      }
      if (explained) continue;
      ++judged;
      seen += white;
      if (k <= -3 || k >= 3) {
        ++flank_judged[k > 0];
        flank_seen[k > 0] += white;
      }
    }
    // Where the half's flanks are judged, each shows it: the half bends there, which a straight far line
    // lying along the half's middle does not.
    if (p_.ring_partner_flanks != 0 && flank_judged[0] > 0 && flank_judged[1] > 0 &&
        (flank_seen[0] == 0 || flank_seen[1] == 0))
      continue;
    if (judged >= 4 && 2 * seen >= judged) return true;
  }
  return false;
}

LineDetector::Cand* LineDetector::new_cand(double nx, double ny, double c, double s0, double s1) {
  if (n_cands_ >= static_cast<int>(cands_.size())) {
    stats_.overflow_lines = true;
    return nullptr;
  }
  Cand& L = cands_[n_cands_++];
  L.nx = nx;
  L.ny = ny;
  L.c = c;
  L.tx = -ny;
  L.ty = nx;
  L.s0 = s0;
  L.s1 = s1;
  L.weight = std::max(s1 - s0, 1.0);
  L.pieces = 1;
  L.thin = 0;
  L.alive = true;
  // The centre segment as a uniform mass of its length: joint fits weigh pieces by length.
  const double x0 = s0 * L.tx + c * nx, y0 = s0 * L.ty + c * ny;
  const double x1 = s1 * L.tx + c * nx, y1 = s1 * L.ty + c * ny;
  const double W = std::max(s1 - s0, 0.5), mxs = 0.5 * (x0 + x1), mys = 0.5 * (y0 + y1);
  const double dx = x1 - x0, dy = y1 - y0;
  L.sn = W;
  L.sx = W * mxs;
  L.sy = W * mys;
  L.sxx = W * (mxs * mxs + dx * dx / 12);
  L.sxy = W * (mxs * mys + dx * dy / 12);
  L.syy = W * (mys * mys + dy * dy / 12);
  return &L;
}

}  // namespace cmdash
