// Step 5, last part: lines cut lengthwise by the image edge, one border seen (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

void LineDetector::edge_candidates(const Camera& cam) {
  // A line running out along the image edge shows one border: its other border lies beyond the edge.
  // Such a line is a straight border with carpet outside, in no accepted pair, with solid white inside
  // that reaches the image edge (not the horizon) within the projected line width but no nearer than
  // about half of it (the centre line is in view); its centre lies half the projected width inside the
  // border. Its white region borders no robot's or ball's colours (a robot's white leg or body cut by
  // the image edge looks the same), and it is outside the robots' boxes.
  const float gmin = static_cast<float>(p_.min_green_fraction);
  for (int a = 0; a < n_pieces_; ++a) {
    const Piece& A = pieces_[a];
    const double len = A.s1 - A.s0;
    if (A.kind != 0 || A.green < gmin || len < p_.min_line_px) continue;
    bool paired = false;
    for (int k = 0; k < n_pairs_ && !paired; ++k) paired = pairs_[k].score >= 0 && (pairs_[k].a == a || pairs_[k].b == a);
    if (paired) continue;
    const double mx = A.cx + 0.5 * (A.s0 + A.s1) * A.tx, my = A.cy + 0.5 * (A.s0 + A.s1) * A.ty;
    if (in_box(mx, my)) continue;
    double w;
    if (!projected_line_width(cam, mx, my, A.tx, A.ty, p_.line_width_mm, &w) ||
        !projected_line_width(cam, mx - 0.5 * w * A.nx, my - 0.5 * w * A.ny, A.tx, A.ty, p_.line_width_mm, &w))
      continue;
    if (w < p_.thin_max_width_px) continue;  // too thin to tell a cut line's white from a border's jitter
    const double reach = w + std::max(p_.width_tolerance_px, p_.width_tolerance_rel * w);
    const int ns = std::max(4, std::min(24, static_cast<int>(len)));
    int cut = 0, white = 0, total = 0;
    for (int k = 0; k < ns; ++k) {
      const double s = A.s0 + (k + 0.5) * len / ns;
      const double bx = A.cx + s * A.tx, by = A.cy + s * A.ty;
      for (double o = 0.5; o <= reach + 1e-9; o += 1.0) {
        const double px = bx - o * A.nx, py = by - o * A.ny;
        const std::uint8_t c = code_at(px, py);
        if (c == kVoid) {
          const bool beyond = px < -0.5 || py < -0.5 || px > width_ - 0.5 || py > height_ - 0.5;
          cut += beyond && o >= 0.5 * w - 1.0;
          break;
        }
        ++total;
        white += c == kWhite;
        if (c != kWhite && c != kUnknown) break;
      }
    }
    if (cut < 0.9 * ns || white < p_.min_interior_white * total) continue;
    {
      const Contour& K = contours_[A.contour];
      int other = 0;
      for (int q = 0; q < K.n; ++q) other += points_[K.begin + q].out == kOther;
      if (10 * other > K.n) continue;
    }
    // The centre line's middle in view (the truth of a line is where its centre line is seen).
    const double cu = mx - 0.5 * w * A.nx, cv = my - 0.5 * w * A.ny;
    if (cu < -0.5 || cv < -0.5 || cu > width_ - 0.5 || cv > height_ - 0.5) continue;
    const double e0 = (A.cx + A.s0 * A.tx) * (-A.ny) + (A.cy + A.s0 * A.ty) * A.nx;
    const double e1 = (A.cx + A.s1 * A.tx) * (-A.ny) + (A.cy + A.s1 * A.ty) * A.nx;
    Cand* L = new_cand(A.nx, A.ny, A.c - 0.5 * w, std::min(e0, e1), std::max(e0, e1));
    if (L == nullptr) return;
    L->width = w;
    L->wexp = w;
    L->green[0] = A.green;
    L->green[1] = 0.f;  // beyond the image edge
  }
}

}  // namespace cmdash
