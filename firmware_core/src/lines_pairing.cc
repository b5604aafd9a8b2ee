// Step 5: pairs of borders that are the two sides of one field line (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

bool LineDetector::gap_bridgeable(double ax, double ay, double bx, double by) const {
  const double len = len2(bx - ax, by - ay);
  const int n = std::max(1, static_cast<int>(len));
  int bad = 0;
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    const std::uint8_t c = code_at(ax + t * (bx - ax), ay + t * (by - ay));
    if (c == kOther || c == kVoid) ++bad;
  }
  return bad == 0;
}

void LineDetector::pair_pieces(const Camera& cam) {
  const double cos_pair = std::cos(p_.pair_angle_deg * kDeg);
  const float gmin = static_cast<float>(p_.min_green_fraction);
  const int cap = static_cast<int>(pairs_.size());
  for (int a = 0; a < n_pieces_; ++a) {
    const Piece& A = pieces_[a];
    if (A.kind != 0 || A.green < gmin) continue;
    for (int b = a + 1; b < n_pieces_; ++b) {
      const Piece& B = pieces_[b];
      if (B.kind != 0 || B.green < gmin) continue;
      const double dot = A.tx * B.tx + A.ty * B.ty;
      if (dot > -cos_pair) continue;
      // B's extent on A's axis, and the overlap.
      const double b0 = (B.cx + B.s0 * B.tx - A.cx) * A.tx + (B.cy + B.s0 * B.ty - A.cy) * A.ty;
      const double b1 = (B.cx + B.s1 * B.tx - A.cx) * A.tx + (B.cy + B.s1 * B.ty - A.cy) * A.ty;
      const double lo = std::max(A.s0, std::min(b0, b1)), hi = std::min(A.s1, std::max(b0, b1));
      const double ov = hi - lo;
      const double lmin = std::min(A.s1 - A.s0, B.s1 - B.s0);
      if (ov < p_.min_overlap_px || ov < 0.25 * lmin) continue;
      // Widths across the white between them, at both ends and the middle of the overlap.
      double err = 0;
      bool ok = true;
      for (int e = 0; e < 3 && ok; ++e) {
        const double s = e == 0 ? lo : e == 1 ? hi : 0.5 * (lo + hi);
        const double px = A.cx + s * A.tx, py = A.cy + s * A.ty;
        const double d = B.c - (B.nx * px + B.ny * py);  // > 0: A lies on B's white side
        const double d2 = A.c - (A.nx * (px + d * B.nx) + A.ny * (py + d * B.ny));
        if (d <= 0 || d2 < -0.5) {
          ok = false;
          break;
        }
        double w;
        if (!projected_line_width(cam, px - 0.5 * d * A.nx, py - 0.5 * d * A.ny, A.tx, A.ty, p_.line_width_mm,
                                  &w)) {
          ok = false;
          break;
        }
        const double tol = std::max(p_.width_tolerance_px, p_.width_tolerance_rel * w);
        if (std::fabs(d - w) > tol) ok = false;
        if (e == 2) err = std::fabs(d - w) / std::max(w, 1.0);
      }
      if (!ok) continue;
      {
        // The white between the two borders is solid: a painted line, not white speckle on the carpet.
        const int ns = std::max(2, std::min(24, static_cast<int>(hi - lo)));
        int white = 0, total = 0;
        for (int k = 0; k < ns; ++k) {
          const double s = lo + (k + 0.5) * (hi - lo) / ns;
          const double px = A.cx + s * A.tx, py = A.cy + s * A.ty;
          const double d = B.c - (B.nx * px + B.ny * py);
          for (const double f : {0.5, 0.25, 0.75}) {
            if (f != 0.5 && d < 4) continue;
            const std::uint8_t cde = code_at(px - f * d * A.nx, py - f * d * A.ny);
            if (cde == kVoid) continue;  // out of view
            ++total;
            white += cde == kWhite;
          }
        }
        if (total == 0 || white < p_.min_interior_white * total) continue;
      }
      if (n_pairs_ >= cap) {
        stats_.overflow_pairs = true;
        break;
      }
      Pair& P = pairs_[n_pairs_++];
      P.a = a;
      P.b = b;
      P.lo = lo;
      P.hi = hi;
      P.score = err + (1 + dot) * 10;
    }
  }
  stats_.pairs = n_pairs_;
}

}  // namespace cmdash
