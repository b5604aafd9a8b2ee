#include <vector>

#include "bench.h"
#include "cmdash/correction.h"

namespace {

// A plausible ERS-7 distortion (darker and bluer towards the corners), Intensity(128) = 1.
const double kCoeffs[18] = {0.5, 0.0, -1.2e-3, 1.0 - 128 * 0.0068, 0.0068, 0.0,
                            -0.3, 0.0, 7.0e-4, 1.0, 0.0, 0.0,
                            0.2, 0.0, -2.0e-4, 1.0, 0.0, 0.0};

struct Fixture {
  cmdash::ColorCorrection corr;
  std::vector<unsigned char> in = cmdash_bench::synthetic_frame(208, 160);
  std::vector<unsigned char> out = std::vector<unsigned char>(208 * 160 * 3);
  Fixture() { corr.build_from_coefficients(kCoeffs, 208, 160); }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

const cmdash_bench::Register reg_apply("correction apply 208x160", 1, [] {
  auto& f = fixture();
  f.corr.apply(cmdash::make_view(f.in.data(), 208, 160, 3), cmdash::make_mutable_view(f.out.data(), 208, 160, 3));
  return static_cast<unsigned>(f.out[1000]);
});

const cmdash_bench::Register reg_inplace("correction apply in place 208x160", 1, [] {
  auto& f = fixture();
  auto view = cmdash::make_mutable_view(f.out.data(), 208, 160, 3);
  f.corr.apply(view.view(), view);
  return static_cast<unsigned>(f.out[1000]);
});

const cmdash_bench::Register reg_build("correction build tables from coefficients", 1, [] {
  cmdash::ColorCorrection c;
  c.build_from_coefficients(kCoeffs, 208, 160);
  return static_cast<unsigned>(c.lut[0][1000]);
});

}  // namespace
