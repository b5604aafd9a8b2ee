// Sensor resetting: poses the current percepts imply, drawn to replace samples when the filter is lost.
//
// Each draw picks one of the generators the frame supports, at random:
//   - two identified points (two beacons, or both posts of one goal): the pose
//     that maps the seen pair onto the model pair (for a goal's two posts, the assignment that puts the
//     robot on the carpet);
//   - one beacon or one post (of a goal's two, at random): a pose on the circle of the seen range
//     around it, looking at it at the seen bearing;
//   - a corner of a type (one of the model's corners of that type, at random) or the centre circle
//     (one of its two directions), with its direction: the pose that maps it onto the model's.
// Lines alone imply no pose. Every draw gets Gaussian noise (reset_pos_sigma, reset_rot_sigma), and
// sensor_reset keeps the likeliest of reset_candidates draws per replaced sample.
#include <cmath>

#include "cmdash/localization.h"

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The pose that sees field point (fx, fy) at robot-frame (rx, ry) with the seen point's direction rh
// at field direction fh.
Pose2 pose_from_oriented(double fx, double fy, double fh, double rx, double ry, double rh) {
  const double th = wrap_angle(fh - rh);
  const double c = std::cos(th), s = std::sin(th);
  return Pose2{fx - (c * rx - s * ry), fy - (s * rx + c * ry), th};
}

// The pose that sees field points A, B at robot-frame a, b.
Pose2 pose_from_pair(double Ax, double Ay, double Bx, double By, double ax, double ay, double bx, double by) {
  const double th = wrap_angle(std::atan2(By - Ay, Bx - Ax) - std::atan2(by - ay, bx - ax));
  const double c = std::cos(th), s = std::sin(th);
  return Pose2{Ax - (c * ax - s * ay), Ay - (s * ax + c * ay), th};
}

// The pose at the seen range of field point (fx, fy), in a random direction, looking at it.
Pose2 pose_on_circle(double fx, double fy, double rx, double ry, Rng* rng) {
  const double r = std::hypot(rx, ry), bearing = std::atan2(ry, rx);
  const double phi = (2 * rng->uniform() - 1) * kPi;  // field direction from the robot to the point
  return Pose2{fx - r * std::cos(phi), fy - r * std::sin(phi), wrap_angle(phi - bearing)};
}

int beacon_index(const FieldModel& f, const FieldBeacon& b) {
  for (int j = 0; j < f.n_beacons; ++j)
    if (f.beacons[j].top == b.top && f.beacons[j].bottom == b.bottom) return j;
  return -1;
}

// A random model post of this colour, or -1.
int random_post(const FieldModel& f, int color, Rng* rng) {
  int idx[FieldModel::kMaxPosts], n = 0;
  for (int j = 0; j < f.n_posts; ++j)
    if (f.posts[j].color == color) idx[n++] = j;
  return n ? idx[static_cast<int>(rng->uniform() * n)] : -1;
}

int random_corner(const FieldModel& f, char type, Rng* rng) {
  int idx[FieldModel::kMaxCorners], n = 0;
  for (int j = 0; j < f.n_corners; ++j)
    if (f.corners[j].type == type) idx[n++] = j;
  return n ? idx[static_cast<int>(rng->uniform() * n)] : -1;
}

// The identified points of the frame: beacons, and posts when both of a goal are seen.
int identified_points(const FieldModel& f, const LocalizationPercepts& obs, Rng* rng, double pts[][4]) {
  int n = 0;
  for (int i = 0; i < obs.n_beacons && n < 8; ++i) {
    const int j = beacon_index(f, obs.beacons[i]);
    if (j >= 0) {
      pts[n][0] = f.beacons[j].x, pts[n][1] = f.beacons[j].y, pts[n][2] = obs.beacons[i].x, pts[n][3] = obs.beacons[i].y;
      ++n;
    }
  }
  (void)rng;
  return n;
}

bool draw_from_goal_pair(const FieldModel& f, const LocalizationPercepts& obs, Pose2* out) {
  for (int i = 0; i < obs.n_posts; ++i)
    for (int k = i + 1; k < obs.n_posts; ++k) {
      if (obs.posts[i].color != obs.posts[k].color) continue;
      int m[2], n = 0;
      for (int j = 0; j < f.n_posts && n < 2; ++j)
        if (f.posts[j].color == obs.posts[i].color) m[n++] = j;
      if (n < 2) continue;
      for (int swap = 0; swap < 2; ++swap) {
        const FieldPost& A = f.posts[m[swap]];
        const FieldPost& B = f.posts[m[1 - swap]];
        const Pose2 q = pose_from_pair(A.x, A.y, B.x, B.y, obs.posts[i].x, obs.posts[i].y, obs.posts[k].x, obs.posts[k].y);
        if (std::fabs(q.x) <= f.half_length && f.on_carpet(q.x, q.y)) {
          *out = q;
          return true;
        }
      }
    }
  return false;
}

}  // namespace

bool pose_from_percepts(const LocalizationParams& p, const FieldModel& f, const LocalizationPercepts& obs, Rng* rng,
                        Pose2* out, const double* facing) {
  double pts[8][4];
  const int n_id = identified_points(f, obs, rng, pts);
  bool goal_pair = false;
  for (int i = 0; i < obs.n_posts && !goal_pair; ++i)
    for (int k = i + 1; k < obs.n_posts; ++k) goal_pair = goal_pair || obs.posts[i].color == obs.posts[k].color;
  // The generators this frame supports, in a fixed order; one is drawn.
  enum { kPair, kGoalPair, kBeacon, kPost, kCorner, kCircle };
  int gens[6], n_gens = 0;
  if (n_id >= 2) gens[n_gens++] = kPair;
  if (goal_pair) gens[n_gens++] = kGoalPair;
  if (n_id >= 1) gens[n_gens++] = kBeacon;
  if (obs.n_posts > 0) gens[n_gens++] = kPost;
  if (obs.n_corners > 0) gens[n_gens++] = kCorner;
  if (obs.has_circle) gens[n_gens++] = kCircle;
  if (n_gens == 0) return false;
  Pose2 q;
  const int gen = gens[static_cast<int>(rng->uniform() * n_gens)];
  switch (gen) {
    case kPair: {
      const int a = static_cast<int>(rng->uniform() * n_id);
      int b = static_cast<int>(rng->uniform() * (n_id - 1));
      if (b >= a) ++b;
      q = pose_from_pair(pts[a][0], pts[a][1], pts[b][0], pts[b][1], pts[a][2], pts[a][3], pts[b][2], pts[b][3]);
      break;
    }
    case kGoalPair:
      if (!draw_from_goal_pair(f, obs, &q)) return false;
      break;
    case kBeacon: {
      const int a = static_cast<int>(rng->uniform() * n_id);
      q = pose_on_circle(pts[a][0], pts[a][1], pts[a][2], pts[a][3], rng);
      break;
    }
    case kPost: {
      const FieldPost& o = obs.posts[static_cast<int>(rng->uniform() * obs.n_posts)];
      const int j = random_post(f, o.color, rng);
      if (j < 0) return false;
      q = pose_on_circle(f.posts[j].x, f.posts[j].y, o.x, o.y, rng);
      break;
    }
    case kCorner: {
      const FieldCorner& o = obs.corners[static_cast<int>(rng->uniform() * obs.n_corners)];
      const int j = random_corner(f, o.type, rng);
      if (j < 0) return false;
      const double flip = (o.type == 'X' && rng->uniform() < 0.5) ? kPi : 0.0;
      q = pose_from_oriented(f.corners[j].x, f.corners[j].y, f.corners[j].heading + flip, o.x, o.y, o.heading);
      break;
    }
    default: {
      const double flip = rng->uniform() < 0.5 ? kPi : 0.0;
      q = pose_from_oriented(0, 0, kPi / 2 + flip, obs.circle_x, obs.circle_y, obs.circle_heading);
      break;
    }
  }
  // Corners and the circle look the same from the field's mirror image: they cannot say which way round
  // the robot is, so the draw keeps the side the filter already believes (a jump of half a turn needs a
  // beacon or a goal post, whose colours tell the halves apart).
  if (facing && (gen == kCorner || gen == kCircle) && std::fabs(wrap_angle(q.theta - *facing)) > 0.5 * kPi)
    q = Pose2{-q.x, -q.y, wrap_angle(q.theta + kPi)};
  q.x += p.reset_pos_sigma * rng->normal();
  q.y += p.reset_pos_sigma * rng->normal();
  q.theta = wrap_angle(q.theta + p.reset_rot_sigma * rng->normal());
  if (!f.on_carpet(q.x, q.y)) return false;
  *out = q;
  return true;
}

int sensor_reset(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                 const LocalizationPercepts& obs, const PerceptEvaluator& eval, int count, SampleSet* s, Rng* rng,
                 const double* facing) {
  int replaced = 0;
  for (int k = 0; k < count && s->n > 0; ++k) {
    Pose2 best;
    double best_ll = -1.0;
    bool any = false;
    for (int c = 0; c < p.reset_candidates; ++c) {
      Pose2 q;
      if (!pose_from_percepts(p, f, obs, rng, &q, facing)) continue;
      const double ll = eval.likelihood(p, f, t, q);
      if (!any || ll > best_ll) best = q, best_ll = ll, any = true;
    }
    if (!any) continue;
    const int i = static_cast<int>(rng->uniform() * s->n);
    s->set_pose(i, best.x, best.y, best.theta);
    if (!s->stuck.empty()) s->stuck[i] = 0;
    ++replaced;
  }
  return replaced;
}

}  // namespace cmdash
