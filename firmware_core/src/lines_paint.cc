// Step 5b: the frame's paint width, from the wide lines the border pairs found (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

double frame_paint_width_mm(const LineParams& p, const float* measured_px, const float* expected_px, int n,
                            float* scratch, int* used) {
  // Each wide line measures the paint against the nominal width's projection at its middle: the crack
  // contours' quantisation (+-0.5 px over both borders) is under an eighth of a line at least 4 px wide.
  // The median is robust to the odd pair that is two lines' borders or a robot's leg.
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (expected_px[i] >= p.paint_min_px && measured_px[i] > 0) scratch[m++] = measured_px[i] / expected_px[i];
  if (used != nullptr) *used = 0;
  if (p.paint_min_lines <= 0 || m < p.paint_min_lines) return p.line_width_mm;
  float* mid = scratch + m / 2;
  std::nth_element(scratch, mid, scratch + m);
  double r = *mid;
  if (m % 2 == 0) r = 0.5 * (r + *std::max_element(scratch, mid));
  if (used != nullptr) *used = m;
  return std::clamp(r * p.line_width_mm, p.paint_min_mm, p.paint_max_mm);
}

}  // namespace cmdash
