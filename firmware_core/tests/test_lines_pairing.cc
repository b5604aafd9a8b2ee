// Step 5 alone (cmdash/lines_pairing.h): border pieces and a code map made here, the pairs it returns.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "cmdash/lines_pairing.h"
#include "ers7_camera.h"

namespace {

using cmdash::LineDetector;
namespace ls = cmdash::line_steps;
constexpr int kW = 208, kH = 160;

// The padded code map of a ground line |x - x0| < half_mm (white) on carpet (green), void off the ground.
std::vector<std::uint8_t> codes_of_line(const cmdash::Camera& cam, double x0, double half_mm) {
  std::vector<std::uint8_t> c(static_cast<std::size_t>(kW + 2) * (kH + 2), ls::kCodeVoid);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      double x, y;
      if (!cam.ground_point(u, v, &x, &y)) continue;
      c[static_cast<std::size_t>(v + 1) * (kW + 2) + u + 1] = std::fabs(x - x0) < half_mm ? ls::kCodeWhite : ls::kCodeGreen;
    }
  return c;
}

// A straight border piece from image point p to q, white on its right (the direction turned +90 degrees,
// v down), its outer side measured all carpet.
LineDetector::Piece border(double pu, double pv, double qu, double qv) {
  LineDetector::Piece b{};
  const double L = std::hypot(qu - pu, qv - pv);
  b.cx = 0.5 * (pu + qu);
  b.cy = 0.5 * (pv + qv);
  b.tx = (qu - pu) / L;
  b.ty = (qv - pv) / L;
  b.nx = b.ty;  // outward: opposite the white side (-ty, tx)
  b.ny = -b.tx;
  b.c = b.nx * b.cx + b.ny * b.cy;
  b.s0 = -0.5 * L;
  b.s1 = 0.5 * L;
  b.green = 1.f;
  b.kind = 0;
  return b;
}

// The image of ground point (x, y).
void image_of(const cmdash::Camera& cam, double x, double y, double* u, double* v) {
  const double P[3] = {x, y, 0};
  ASSERT_TRUE(cam.project(P, u, v));
}

struct Case {
  std::vector<LineDetector::Piece> pieces;
  std::vector<LineDetector::Pair> pairs = std::vector<LineDetector::Pair>(8);
  ls::PairOutputs run(const cmdash::Camera& cam, const std::vector<std::uint8_t>& codes) {
    ls::PairInputs in;
    in.pieces = pieces.data();
    in.n_pieces = static_cast<int>(pieces.size());
    in.codes = ls::CodeView{codes.data(), kW, kH, kW + 2};
    in.camera = &cam;
    ls::PairOutputs out;
    out.pairs = pairs.data();
    out.capacity = static_cast<int>(pairs.size());
    ls::pair_borders(ls::PairParams::from(cmdash::LineParams()), in, &out);
    return out;
  }
};

TEST(LinesPairing, TheTwoBordersOfALineOneWidthApartPair) {
  const cmdash::Camera cam = cmdash_testing::ers7_camera(220, 0.5, 0.0, 0.0, 100);
  const auto codes = codes_of_line(cam, 500, 12.5);
  double a1u, a1v, a2u, a2v, b1u, b1v, b2u, b2v;
  // The near border (x = 487.5) runs towards +y (right to left in the image), so the white beyond it
  // (up the image) is on its right; the far border (x = 512.5) runs back.
  image_of(cam, 487.5, 200, &a1u, &a1v);
  image_of(cam, 487.5, -200, &a2u, &a2v);
  image_of(cam, 512.5, -200, &b1u, &b1v);
  image_of(cam, 512.5, 200, &b2u, &b2v);
  Case k;
  k.pieces = {border(a2u, a2v, a1u, a1v), border(b2u, b2v, b1u, b1v)};
  // The near border's outer side (its normal) points down the image, towards the camera.
  ASSERT_GT(k.pieces[0].ny, 0.0);
  const ls::PairOutputs out = k.run(cam, codes);
  ASSERT_EQ(out.n, 1);
  EXPECT_FALSE(out.overflow);
  EXPECT_EQ(k.pairs[0].a, 0);
  EXPECT_EQ(k.pairs[0].b, 1);
  EXPECT_LT(k.pairs[0].lo, k.pairs[0].hi);
}

TEST(LinesPairing, BordersTooFarApartSameSenseOrWithoutCarpetDoNotPair) {
  const cmdash::Camera cam = cmdash_testing::ers7_camera(220, 0.5, 0.0, 0.0, 100);
  const auto wide = codes_of_line(cam, 500, 60);  // 120 mm of white: no field line
  double a1u, a1v, a2u, a2v, b1u, b1v, b2u, b2v;
  image_of(cam, 440, 200, &a1u, &a1v);
  image_of(cam, 440, -200, &a2u, &a2v);
  image_of(cam, 560, -200, &b1u, &b1v);
  image_of(cam, 560, 200, &b2u, &b2v);
  Case far;
  far.pieces = {border(a2u, a2v, a1u, a1v), border(b2u, b2v, b1u, b1v)};
  EXPECT_EQ(far.run(cam, wide).n, 0);
  const auto line = codes_of_line(cam, 500, 12.5);
  image_of(cam, 487.5, 200, &a1u, &a1v);
  image_of(cam, 487.5, -200, &a2u, &a2v);
  image_of(cam, 512.5, -200, &b1u, &b1v);
  image_of(cam, 512.5, 200, &b2u, &b2v);
  Case same;
  same.pieces = {border(a2u, a2v, a1u, a1v), border(b1u, b1v, b2u, b2v)};
  EXPECT_EQ(same.run(cam, line).n, 0);
  Case no_carpet;
  no_carpet.pieces = {border(a2u, a2v, a1u, a1v), border(b2u, b2v, b1u, b1v)};
  no_carpet.pieces[1].green = 0.3f;
  EXPECT_EQ(no_carpet.run(cam, line).n, 0);
  Case full;
  full.pieces = {border(a2u, a2v, a1u, a1v), border(b2u, b2v, b1u, b1v)};
  full.pairs.resize(0);
  const ls::PairOutputs out = full.run(cam, line);
  EXPECT_EQ(out.n, 0);
  EXPECT_TRUE(out.overflow);
}

}  // namespace
