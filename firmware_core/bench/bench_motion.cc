#include <cmath>

#include "bench.h"
#include "cmdash/motion.h"

namespace {

// 1000 ticks of a behaviour that keeps changing its mind: every tick is bounded, many are clamped.
const cmdash_bench::Register reg("motion pipeline step (1000 ticks)", 1000, [] {
  static cmdash::MotionPipeline pipe;
  cmdash::Command odo, motor;
  unsigned sum = 0;
  for (int k = 0; k < 1000; ++k) {
    const double s = std::sin(0.05 * k);
    const cmdash::Command req{600.0 * s, 300.0 * std::cos(0.03 * k), 4.0 * s};
    sum += pipe.step(req, &odo, &motor);
  }
  return sum + static_cast<unsigned>(std::fabs(motor.a) * 1000.0);
});

}  // namespace
