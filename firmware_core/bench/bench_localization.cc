#include <cmath>

#include "bench.h"
#include "cmdash/localization.h"

namespace {

// A busy frame's percepts, seen from (1300, 0, 0) near the yellow penalty area: the field's lines within
// 2 m (5 of them, clipped), the corners and both yellow posts and a beacon within 2 m (most frames have fewer).
void seen(double fx, double fy, float* x, float* y) {
  *x = static_cast<float>(fx - 1300.0), *y = static_cast<float>(fy);
}
cmdash::LocalizationPercepts busy_frame() {
  const cmdash::FieldModel f = cmdash::field_2005();
  cmdash::LocalizationPercepts o;
  float x1, y1, x2, y2;
  const double lines[5][4] = {{2050, -650, 2050, 650}, {2050, 650, 2700, 650}, {2050, -650, 2700, -650},
                              {2700, -1200, 2700, 1200}, {300, 1800, 2700, 1800}};
  for (const auto& l : lines) {
    seen(l[0], l[1], &x1, &y1);
    seen(l[2], l[3], &x2, &y2);
    o.add_line(x1, y1, x2, y2);
  }
  for (int i = 0; i < f.n_corners; ++i) {
    seen(f.corners[i].x, f.corners[i].y, &x1, &y1);
    if (std::hypot(x1, y1) < 1500) o.add_corner(f.corners[i].type, x1, y1, f.corners[i].heading);
  }
  for (int i = 0; i < 2; ++i) {
    seen(f.posts[i].x, f.posts[i].y, &x1, &y1);
    o.add_post(f.posts[i].color, x1, y1);
  }
  seen(f.beacons[0].x, f.beacons[0].y, &x1, &y1);
  o.add_beacon(f.beacons[0].top, f.beacons[0].bottom, x1, y1);
  return o;
}

// The typical frame: two of those lines, one corner and the beacon (about the 90th percentile of the
// vision's percepts per frame on rendered runs; cmdash_tools/bench/localization.py measures the same two).
cmdash::LocalizationPercepts typical_frame() {
  const cmdash::LocalizationPercepts b = busy_frame();
  cmdash::LocalizationPercepts o;
  for (int i = 0; i < 2; ++i) o.add_line(b.lines[i].x1, b.lines[i].y1, b.lines[i].x2, b.lines[i].y2);
  o.add_corner(b.corners[0].type, b.corners[0].x, b.corners[0].y, b.corners[0].heading);
  o.add_beacon(b.beacons[0].top, b.beacons[0].bottom, b.beacons[0].x, b.beacons[0].y);
  return o;
}

// One update (motion + every percept of the frame) with 200 samples. Standing still, tracking: odometry
// moves a little, the percepts agree with the pose.
unsigned update(cmdash::Localizer* loc, const cmdash::LocalizationPercepts& obs, double* t) {
  *t += 1;
  cmdash::LocalizationResult r;
  loc->update(cmdash::Pose2{0.1 * *t, 0, 0.0}, obs, &r);
  return static_cast<unsigned>(r.cluster + r.resets);
}
cmdash::Localizer tracking() {
  cmdash::Localizer l;
  l.init();
  l.reset_to(cmdash::Pose2{1300, 0, 0}, 100, 0.1);
  return l;
}

// The busy frame: 5 lines, 4 corners (2 L, 2 X), 2 posts, 1 beacon (the "busier case").
const cmdash_bench::Register reg("localization update, 200 samples, busy frame", 1, [] {
  static cmdash::Localizer loc = tracking();
  static const cmdash::LocalizationPercepts obs = busy_frame();
  static double t = 0;
  return update(&loc, obs, &t);
});
const cmdash_bench::Register reg_typical("localization update, 200 samples, typical frame", 1, [] {
  static cmdash::Localizer loc = tracking();
  static const cmdash::LocalizationPercepts obs = typical_frame();
  static double t = 0;
  return update(&loc, obs, &t);
});

}  // namespace
