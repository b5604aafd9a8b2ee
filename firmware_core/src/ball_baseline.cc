#include "cmdash/ball_baseline.h"

namespace cmdash {

void SingleBallFilter::step(double t_now, const BallReading* readings, int n_readings) {
  if (active) ball_propagate(&g, t_now - t, params.friction, params.q_pos, params.q_vel);
  t = t_now;
  for (int k = 0; k < n_readings; ++k) {
    if (!active) {
      g = ball_at(readings[k].z[0], readings[k].z[1], readings[k].R, params.new_vel_sigma);
      active = true;
      continue;
    }
    ball_update(&g, readings[k].z, readings[k].R);
  }
}

}  // namespace cmdash
