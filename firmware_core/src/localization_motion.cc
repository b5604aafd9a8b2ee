// Motion update: every sample moves by the odometry difference, in its own heading, with Gaussian
// noise whose sigma grows with the distance travelled and the angle turned (a walk's slip is
// proportional to how far it walks), plus a floor per update for pushes the odometry cannot see. Stuck
// samples (they become so with chance stuck_share, stay so with stuck_stay) stay where they were: the
// robot may be blocked, and being blocked lasts.
#include <array>
#include <cmath>

#include "cmdash/localization.h"

namespace cmdash {

namespace {

// Motion noise from a table of 1024 normal quantiles (one generator step per draw, no log or sqrt: three
// draws per sample were an eighth of an update), scaled to unit variance; its tails end at 3.3 sigma,
// which a walk's slip does not need.
struct NormalTable {
  std::array<double, 1024> q{};
  NormalTable() {
    double var = 0;
    for (std::size_t k = 0; k < q.size(); ++k) {
      const double p = (static_cast<double>(k) + 0.5) / static_cast<double>(q.size());
      double lo = -8, hi = 8;  // bisection on the normal CDF 0.5 erfc(-x / sqrt 2)
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      q[k] = 0.5 * (lo + hi);
      var += q[k] * q[k];
    }
    const double scale = 1.0 / std::sqrt(var / static_cast<double>(q.size()));
    for (double& v : q) v *= scale;
  }
  double draw(Rng* rng) const { return q[static_cast<std::size_t>(rng->next() >> 54)]; }
};

const NormalTable& normal_table() {
  static const NormalTable t;  // built on the first motion update (the Localizer's init() makes none)
  return t;
}

}  // namespace

void motion_update(const LocalizationParams& p, const Pose2& delta, double stuck_share, SampleSet* s, Rng* rng) {
  const double dist = std::hypot(delta.x, delta.y);
  const double turn = std::fabs(delta.theta);
  const double st = p.trans_floor + p.trans_per_mm * dist + p.trans_per_rad * turn;
  const double sr = p.rot_floor + p.rot_per_rad * turn + p.rot_per_mm * dist;
  const NormalTable& nt = normal_table();
  for (int i = 0; i < s->n; ++i) {
    // A stuck sample stands for "the legs moved, the robot did not": only the floor's noise.
    const bool stuck = s->stuck[i] ? rng->uniform() < p.stuck_stay : stuck_share > 0 && rng->uniform() < stuck_share;
    s->stuck[i] = stuck ? 1 : 0;
    const double dx = stuck ? p.trans_floor * nt.draw(rng) : delta.x + st * nt.draw(rng);
    const double dy = stuck ? p.trans_floor * nt.draw(rng) : delta.y + st * nt.draw(rng);
    const double da = stuck ? p.rot_floor * nt.draw(rng) : delta.theta + sr * nt.draw(rng);
    const double c = s->cos_t[i], sn = s->sin_t[i];  // of the heading before the step
    s->set_pose(i, s->x[i] + c * dx - sn * dy, s->y[i] + sn * dx + c * dy, wrap_near(s->theta[i] + da));
  }
}

}  // namespace cmdash
