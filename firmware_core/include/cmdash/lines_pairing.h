// Step 5 of the line stage as a function over explicit inputs and outputs (docs/vision.md, "Pairs of
// borders"): the straight pieces that are the two borders of one field line. The detector composes it
// (LineDetector::detect); tests call it on pieces and a code map of their own.
#pragma once
#include <cstddef>
#include <cstdint>

#include "cmdash/camera.h"
#include "cmdash/lines.h"

namespace cmdash::line_steps {

// The detector's pixel codes (one byte a pixel).
constexpr std::uint8_t kCodeVoid = 0, kCodeWhite = 1, kCodeGreen = 2, kCodeOther = 3, kCodeUnknown = 4;

// A code map padded by one void pixel on every side: `code` points at the padded buffer's first byte,
// (width + 2) x (height + 2) bytes with row stride `stride`; pixel (u, v) is at (v + 1) * stride + u + 1.
struct CodeView {
  const std::uint8_t* code = nullptr;
  int width = 0, height = 0, stride = 0;
  // The code of the pixel holding image point (u, v) (px; integer = pixel centre; rounded half up), void
  // outside the image.
  std::uint8_t at(double u, double v) const {
    const int x = static_cast<int>(u + 1.5) - 1, y = static_cast<int>(v + 1.5) - 1;  // round half up, >= -1
    if (u < -1.5 || v < -1.5 || x > width || y > height) return kCodeVoid;
    return code[static_cast<std::size_t>(y + 1) * stride + (x + 1)];
  }
};

// LineParams' pairing fields (px unless told).
struct PairParams {
  double line_width_mm = 25.0;       // the nominal paint width projected at each place
  double pair_angle_deg = 12.0;      // the borders run in opposite senses within this
  double width_tolerance_px = 1.6;   // |measured - projected width| <= max(px, rel x projected)
  double width_tolerance_rel = 0.45;
  double min_overlap_px = 2.0;       // and at least a quarter of the shorter border
  double min_green_fraction = 0.6;   // each border's measured carpet beyond it (Piece::green)
  double min_interior_white = 0.85;  // of the samples between the two borders
  static PairParams from(const LineParams& p);
};

struct PairInputs {
  const LineDetector::Piece* pieces = nullptr;  // image px; kind 0 = straight (only those pair)
  int n_pieces = 0;
  CodeView codes;
  const Camera* camera = nullptr;               // for the projected line width
};

struct PairOutputs {
  LineDetector::Pair* pairs = nullptr;  // caller's buffer of `capacity` records
  int capacity = 0;
  int n = 0;                            // pairs written
  bool overflow = false;                // more pairs than capacity (the rest dropped)
};

// Every pair (a, b), a < b, of straight pieces that run in opposite senses, overlap, face each other
// across solid white and are as far apart as the line's width projected there (checked at both ends and
// the middle of their overlap), each with its overlap [lo, hi] along a and a score (relative width error
// at the middle plus the directions' disagreement). Allocates nothing.
void pair_borders(const PairParams& p, const PairInputs& in, PairOutputs* out);

}  // namespace cmdash::line_steps
