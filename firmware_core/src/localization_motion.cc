// Motion update: every sample moves by the odometry difference, in its own heading, with Gaussian
// noise whose sigma grows with the distance travelled and the angle turned (a walk's slip is
// proportional to how far it walks), plus a floor per update for pushes the odometry cannot see. Stuck
// samples (they become so with chance stuck_share, stay so with stuck_stay) stay where they were: the
// robot may be blocked, and being blocked lasts.
#include <cmath>

#include "cmdash/localization.h"

namespace cmdash {

void motion_update(const LocalizationParams& p, const Pose2& delta, double stuck_share, SampleSet* s, Rng* rng) {
  const double dist = std::hypot(delta.x, delta.y);
  const double turn = std::fabs(delta.theta);
  const double st = p.trans_floor + p.trans_per_mm * dist + p.trans_per_rad * turn;
  const double sr = p.rot_floor + p.rot_per_rad * turn + p.rot_per_mm * dist;
  for (int i = 0; i < s->n; ++i) {
    // A stuck sample stands for "the legs moved, the robot did not": only the floor's noise.
    const bool stuck = s->stuck[i] ? rng->uniform() < p.stuck_stay : stuck_share > 0 && rng->uniform() < stuck_share;
    s->stuck[i] = stuck ? 1 : 0;
    const double dx = stuck ? p.trans_floor * rng->normal() : delta.x + st * rng->normal();
    const double dy = stuck ? p.trans_floor * rng->normal() : delta.y + st * rng->normal();
    const double da = stuck ? p.rot_floor * rng->normal() : delta.theta + sr * rng->normal();
    const double c = std::cos(s->theta[i]), sn = std::sin(s->theta[i]);
    s->x[i] += c * dx - sn * dy;
    s->y[i] += sn * dx + c * dy;
    s->theta[i] = wrap_near(s->theta[i] + da);
  }
}

}  // namespace cmdash
