// The baseline the multi-hypothesis tracker is measured against: one ball Kalman filter (the same
// motion and measurement model, ball_filter.h) fed every reading the world model gets, teammates'
// reports merged as measurements, with one constant process noise and no gating.
#pragma once

#include "cmdash/ball_tracker.h"

namespace cmdash {

struct SingleFilterParams {
  double friction = 500.0;   // mm/s^2
  double q_pos = 3.0e4;      // mm^2/s
  double q_vel = 2.0e5;      // mm^2/s^3
  double new_vel_sigma = 300.0;
};

class SingleBallFilter {
 public:
  SingleFilterParams params;
  BallGaussian g;
  bool active = false;
  double t = 0;

  void reset() { active = false; }
  // Propagate to t_now, then update with each reading in turn (the first reading starts the filter).
  void step(double t_now, const BallReading* readings, int n_readings);
};

}  // namespace cmdash
