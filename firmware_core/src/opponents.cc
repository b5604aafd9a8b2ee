#include "cmdash/opponents.h"

#include <cmath>

namespace cmdash {

void OpponentStore::add(double x, double y, double t_seen, int from) {
  int slot = n;
  if (n == kMaxOpponentObservations) {
    slot = 0;
    for (int i = 1; i < n; ++i)
      if (obs[i].t_seen < obs[slot].t_seen) slot = i;
    if (obs[slot].t_seen > t_seen) return;
    ++replaced;
  } else {
    ++n;
  }
  obs[slot] = OpponentObservation{x, y, t_seen, from};
}

void OpponentStore::expire(double t) {
  int k = 0;
  for (int i = 0; i < n; ++i)
    if (t - obs[i].t_seen < params.keep) obs[k++] = obs[i];
  n = k;
}

int OpponentStore::query(double t, double x0, double y0, double x1, double y1, int* out, int max_out) const {
  const double lx = std::fmin(x0, x1), hx = std::fmax(x0, x1), ly = std::fmin(y0, y1), hy = std::fmax(y0, y1);
  int found = 0;
  for (int i = 0; i < n; ++i) {
    const OpponentObservation& o = obs[i];
    if (!(t - o.t_seen < params.keep)) continue;
    if (o.x < lx || o.x > hx || o.y < ly || o.y > hy) continue;
    if (found < max_out) out[found] = i;
    ++found;
  }
  return found;
}

}  // namespace cmdash
