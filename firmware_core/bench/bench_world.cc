#include <cmath>

#include "bench.h"
#include "cmdash/world_model.h"

namespace {

// The robot facing +x with ten hypotheses behind it (out of view): each step propagates all ten,
// updates one with a vision reading, sets two teammates' slots and selects.
void seed_hypotheses(cmdash::WorldModel& w, cmdash::WorldInput& in) {
  w.reset();
  for (int i = 0; i < 10; ++i) {
    in.t = 0.01 * i;
    in.has_ball = true;
    in.ball[0] = -1000.0;
    in.ball[1] = -1800.0 + 400.0 * i;
    w.step(in);
  }
}

const cmdash_bench::Register reg("world model step, 10 hypotheses (500 steps)", 500, [] {
  static cmdash::WorldModel w;
  static cmdash::WorldInput in;
  static bool init = false;
  if (!init) {
    constexpr double kPi = 3.14159265358979323846;
    in.camera.fx = 104 / std::tan(28.45 * kPi / 180);
    in.camera.fy = 80 / std::tan(22.6 * kPi / 180);
    const double c = std::cos(0.3), s = std::sin(0.3);
    const double R[3][3] = {{-0.0, -s, c}, {-1, 0, 0}, {0, -c, -s}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) in.camera.T[i][j] = R[i][j];
    in.camera.T[2][3] = 240;
    // Readings precise enough that ten balls 400 mm apart stay ten hypotheses.
    w.params.radial_sigma_per_mm = 0.02;
    w.params.tangential_sigma_per_mm = 0.01;
    in.n_mates = 2;
    for (int k = 0; k < 2; ++k) {
      in.mates[k].player = k + 1;
      in.mates[k].role = cmdash::Role::Defender;
      in.mates[k].has_ball = true;
      in.mates[k].ball[0] = 500.0 * k;
      in.mates[k].cov[0][0] = in.mates[k].cov[1][1] = 1e4;
      in.mates[k].age = 0.3;
    }
    init = true;
  }
  seed_hypotheses(w, in);
  unsigned sum = 0;
  for (int k = 0; k < 500; ++k) {
    in.t = 0.1 + k / 30.0;
    in.ball[1] = -1800.0 + 400.0 * (k % 10);
    w.step(in);
    sum += static_cast<unsigned>(w.tracker.n) + static_cast<unsigned>(w.selection.index);
  }
  return sum;
});

}  // namespace
