#include "cmdash/ball_filter.h"

#include <cmath>

namespace cmdash {

BallGaussian ball_at(double x, double y, double pos_sigma, double vel_sigma) {
  const double C[2][2] = {{pos_sigma * pos_sigma, 0}, {0, pos_sigma * pos_sigma}};
  return ball_at(x, y, C, vel_sigma);
}

BallGaussian ball_at(double x, double y, const double C[2][2], double vel_sigma) {
  BallGaussian g;
  g.x[0] = x;
  g.x[1] = y;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) g.P[i][j] = C[i][j];
  g.P[2][2] = g.P[3][3] = vel_sigma * vel_sigma;
  return g;
}

void ball_propagate(BallGaussian* g, double dt, double friction, double q_pos, double q_vel) {
  if (!(dt > 0)) return;
  const double speed = std::hypot(g->x[2], g->x[3]);
  const double k = speed > 0 ? std::fmax(0.0, 1.0 - friction * dt / speed) : 0.0;
  // The mean: position advances by the mean of the old and new velocity, exact for a constant
  // deceleration that does not stop within dt; a ball that stops within dt moves by its stop distance.
  const double a = 0.5 * dt * (1.0 + k);
  double F[4][4] = {{1, 0, a, 0}, {0, 1, 0, a}, {0, 0, k, 0}, {0, 0, 0, k}};
  if (k == 0.0 && speed > 0) {
    const double t_stop = speed / friction;
    F[0][2] = F[1][3] = 0.5 * t_stop;
  }
  // The covariance: friction takes friction * dt off the speed of every velocity the filter holds
  // possible, not only off the mean's. Linearised over the velocity's spread (the rms speed
  // sqrt(|v|^2 + tr P_v) in place of |v|), a ball at rest with an uncertain velocity keeps most of that
  // uncertainty (it may have been set rolling), while a spread smaller than friction * dt still stops.
  // At the mean (k) a filter at rest would have its velocity covariance zeroed every step.
  const double rms = std::sqrt(speed * speed + std::fmax(0.0, g->P[2][2] + g->P[3][3]));
  const double kc = rms > 0 ? std::fmax(0.0, 1.0 - friction * dt / rms) : 0.0;
  double G[4][4] = {{1, 0, 0.5 * dt * (1.0 + kc), 0}, {0, 1, 0, 0.5 * dt * (1.0 + kc)}, {0, 0, kc, 0}, {0, 0, 0, kc}};
  if (kc == 0.0 && speed > 0) G[0][2] = G[1][3] = F[0][2];
  double x[4];
  for (int i = 0; i < 4; ++i) {
    x[i] = 0;
    for (int j = 0; j < 4; ++j) x[i] += F[i][j] * g->x[j];
  }
  double FP[4][4], P[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      FP[i][j] = 0;
      for (int m = 0; m < 4; ++m) FP[i][j] += G[i][m] * g->P[m][j];
    }
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      P[i][j] = 0;
      for (int m = 0; m < 4; ++m) P[i][j] += FP[i][m] * G[j][m];
    }
  // Continuous white-noise accelerations on velocity (q_vel) and a random walk on position (q_pos).
  const double qv = q_vel * dt, qp = q_pos * dt + q_vel * dt * dt * dt / 3.0, qc = q_vel * dt * dt / 2.0;
  for (int i = 0; i < 2; ++i) {
    P[i][i] += qp;
    P[i + 2][i + 2] += qv;
    P[i][i + 2] += qc;
    P[i + 2][i] += qc;
  }
  for (int i = 0; i < 4; ++i) {
    g->x[i] = x[i];
    for (int j = 0; j < 4; ++j) g->P[i][j] = 0.5 * (P[i][j] + P[j][i]);
  }
}

namespace {

// S = P_pos + R and its inverse; false when singular.
bool innovation(const BallGaussian& g, const double R[2][2], double Si[2][2]) {
  const double s00 = g.P[0][0] + R[0][0], s01 = 0.5 * (g.P[0][1] + g.P[1][0] + R[0][1] + R[1][0]),
               s11 = g.P[1][1] + R[1][1];
  const double det = s00 * s11 - s01 * s01;
  if (!(det > 1e-12) || !std::isfinite(det)) return false;
  Si[0][0] = s11 / det;
  Si[1][1] = s00 / det;
  Si[0][1] = Si[1][0] = -s01 / det;
  return true;
}

}  // namespace

double ball_mahalanobis2(const BallGaussian& g, const double z[2], const double R[2][2]) {
  double Si[2][2];
  if (!innovation(g, R, Si)) return 1e300;
  const double d0 = z[0] - g.x[0], d1 = z[1] - g.x[1];
  return d0 * (Si[0][0] * d0 + Si[0][1] * d1) + d1 * (Si[1][0] * d0 + Si[1][1] * d1);
}

bool ball_update(BallGaussian* g, const double z[2], const double R[2][2]) {
  double Si[2][2];
  if (!innovation(*g, R, Si)) return false;
  // K = P H^T S^-1, with H picking the position: P H^T is P's first two columns.
  double K[4][2];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 2; ++j) K[i][j] = g->P[i][0] * Si[0][j] + g->P[i][1] * Si[1][j];
  const double d0 = z[0] - g->x[0], d1 = z[1] - g->x[1];
  for (int i = 0; i < 4; ++i) g->x[i] += K[i][0] * d0 + K[i][1] * d1;
  // Joseph form, (I - K H) P (I - K H)^T + K R K^T, keeps P symmetric and positive.
  double A[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) A[i][j] = (i == j ? 1.0 : 0.0) - (j < 2 ? K[i][j] : 0.0);
  double AP[4][4], P[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      AP[i][j] = 0;
      for (int m = 0; m < 4; ++m) AP[i][j] += A[i][m] * g->P[m][j];
    }
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      P[i][j] = 0;
      for (int m = 0; m < 4; ++m) P[i][j] += AP[i][m] * A[j][m];
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) P[i][j] += K[i][a] * R[a][b] * K[j][b];
    }
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) g->P[i][j] = 0.5 * (P[i][j] + P[j][i]);
  return true;
}

double ball_sigma_max(const BallGaussian& g) {
  const double a = g.P[0][0], b = 0.5 * (g.P[0][1] + g.P[1][0]), c = g.P[1][1];
  const double l = 0.5 * (a + c) + std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  return std::sqrt(std::fmax(l, 0.0));
}

double ball_sigma_geo(const BallGaussian& g) {
  const double det = g.P[0][0] * g.P[1][1] - g.P[0][1] * g.P[1][0];
  return std::sqrt(std::sqrt(std::fmax(det, 0.0)));
}

}  // namespace cmdash
