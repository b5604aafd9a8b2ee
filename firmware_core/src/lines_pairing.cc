// Step 5: pairs of borders that are the two sides of one field line (docs/vision.md).
#include "cmdash/lines_pairing.h"
#include "lines_internal.h"

static_assert(cmdash::line_steps::kCodeVoid == cmdash::kVoid && cmdash::line_steps::kCodeWhite == cmdash::kWhite &&
                  cmdash::line_steps::kCodeGreen == cmdash::kGreen && cmdash::line_steps::kCodeOther == cmdash::kOther &&
                  cmdash::line_steps::kCodeUnknown == cmdash::kUnknown,
              "the step API's pixel codes are the detector's");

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

namespace line_steps {

PairParams PairParams::from(const LineParams& p) {
  PairParams q;
  q.line_width_mm = p.line_width_mm;
  q.pair_angle_deg = p.pair_angle_deg;
  q.width_tolerance_px = p.width_tolerance_px;
  q.width_tolerance_rel = p.width_tolerance_rel;
  q.min_overlap_px = p.min_overlap_px;
  q.min_green_fraction = p.min_green_fraction;
  q.min_interior_white = p.min_interior_white;
  return q;
}

void pair_borders(const PairParams& p, const PairInputs& in, PairOutputs* out) {
  using Piece = LineDetector::Piece;
  using Pair = LineDetector::Pair;
  const Camera& cam = *in.camera;
  auto code_at = [&in](double u, double v) { return in.codes.at(u, v); };
  const double cos_pair = std::cos(p.pair_angle_deg * kDeg);
  const float gmin = static_cast<float>(p.min_green_fraction);
  const int cap = out->capacity;
  out->n = 0;
  out->overflow = false;
  for (int a = 0; a < in.n_pieces; ++a) {
    const Piece& A = in.pieces[a];
    if (A.kind != 0 || A.green < gmin) continue;
    for (int b = a + 1; b < in.n_pieces; ++b) {
      const Piece& B = in.pieces[b];
      if (B.kind != 0 || B.green < gmin) continue;
      const double dot = A.tx * B.tx + A.ty * B.ty;
      if (dot > -cos_pair) continue;
      // B's extent on A's axis, and the overlap.
      const double b0 = (B.cx + B.s0 * B.tx - A.cx) * A.tx + (B.cy + B.s0 * B.ty - A.cy) * A.ty;
      const double b1 = (B.cx + B.s1 * B.tx - A.cx) * A.tx + (B.cy + B.s1 * B.ty - A.cy) * A.ty;
      const double lo = std::max(A.s0, std::min(b0, b1)), hi = std::min(A.s1, std::max(b0, b1));
      const double ov = hi - lo;
      const double lmin = std::min(A.s1 - A.s0, B.s1 - B.s0);
      if (ov < p.min_overlap_px || ov < 0.25 * lmin) continue;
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
        if (!projected_line_width(cam, px - 0.5 * d * A.nx, py - 0.5 * d * A.ny, A.tx, A.ty, p.line_width_mm,
                                  &w)) {
          ok = false;
          break;
        }
        const double tol = std::max(p.width_tolerance_px, p.width_tolerance_rel * w);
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
        if (total == 0 || white < p.min_interior_white * total) continue;
      }
      if (out->n >= cap) {
        out->overflow = true;
        break;
      }
      Pair& P = out->pairs[out->n++];
      P.a = a;
      P.b = b;
      P.lo = lo;
      P.hi = hi;
      P.score = err + (1 + dot) * 10;
    }
  }
}

}  // namespace line_steps

void LineDetector::pair_pieces(const Camera& cam) {
  line_steps::PairInputs in;
  in.pieces = pieces_.data();
  in.n_pieces = n_pieces_;
  in.codes = line_steps::CodeView{code_.data(), width_, height_, stride_};
  in.camera = &cam;
  line_steps::PairOutputs out;
  out.pairs = pairs_.data();
  out.capacity = static_cast<int>(pairs_.size());
  line_steps::pair_borders(line_steps::PairParams::from(p_), in, &out);
  n_pairs_ = out.n;
  stats_.overflow_pairs = stats_.overflow_pairs || out.overflow;
  stats_.pairs = n_pairs_;
}

}  // namespace cmdash
