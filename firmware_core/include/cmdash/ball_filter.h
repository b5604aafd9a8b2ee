// One ball Kalman filter: the state, its propagation with rolling friction, and the position update
// (CMDash'05 report, section 4; docs/worldmodel.md). Shared by the multi-hypothesis tracker and the
// single-filter baseline, so that both use the same motion and measurement model.
//
// State, field frame: (x, y) mm and (vx, vy) mm/s; P its 4x4 covariance (mm, mm/s).
#pragma once

namespace cmdash {

struct BallGaussian {
  double x[4] = {0, 0, 0, 0};
  double P[4][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};
};

// A ball at rest at (x, y) with an isotropic position sigma and velocity sigma.
BallGaussian ball_at(double x, double y, double pos_sigma, double vel_sigma);
// The same with a full position covariance C (mm^2).
BallGaussian ball_at(double x, double y, const double C[2][2], double vel_sigma);

// Propagate by dt (s). Rolling friction is a constant deceleration `friction` (mm/s^2) against the
// velocity until the ball stops (the carpet's rolling resistance does not depend on speed); the
// filter linearises it as the scalar factor k = max(0, 1 - friction dt / |v|) on the velocity, with
// the position advancing by the mean of the old and new velocity. q_pos (mm^2/s) and q_vel
// (mm^2/s^3) are the white-noise densities added to the position and velocity variances.
void ball_propagate(BallGaussian* g, double dt, double friction, double q_pos, double q_vel);

// Squared Mahalanobis distance of a position reading z (mm) with covariance R (mm^2) from the
// filter's predicted position: d^T (P_pos + R)^-1 d. Returns a huge value for a singular S.
double ball_mahalanobis2(const BallGaussian& g, const double z[2], const double R[2][2]);

// Kalman update with a position reading z and covariance R. Returns false (no change) when the
// innovation covariance is singular.
bool ball_update(BallGaussian* g, const double z[2], const double R[2][2]);

// sqrt of the largest eigenvalue of the position covariance (mm): the filter's worst-axis sigma.
double ball_sigma_max(const BallGaussian& g);
// sqrt(det(P_pos))^(1/2): a scale of the position uncertainty (mm), the geometric-mean sigma.
double ball_sigma_geo(const BallGaussian& g);

}  // namespace cmdash
