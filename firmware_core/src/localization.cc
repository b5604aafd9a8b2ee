// The localization stage: its state and the order of its steps (the steps are in localization_*.cc).
#include "cmdash/localization.h"

#include <algorithm>
#include <cmath>

namespace cmdash {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

const char* localization_status_name(LocalizationStatus s) {
  switch (s) {
    case LocalizationStatus::Ok: return "ok";
    case LocalizationStatus::NotInitialised: return "localizer not initialised";
    case LocalizationStatus::BadParams: return "bad localization parameters";
    case LocalizationStatus::BadInput: return "odometry pose is not finite";
  }
  return "unknown status";
}

bool LocalizationPercepts::add_line(float x1, float y1, float x2, float y2) {
  if (n_lines >= kMaxLines) return false;
  lines[n_lines++] = FieldSegment{x1, y1, x2, y2};
  return true;
}
bool LocalizationPercepts::add_corner(char type, float x, float y, float heading) {
  if (n_corners >= kMaxCorners) return false;
  corners[n_corners++] = FieldCorner{type, x, y, heading};
  return true;
}
bool LocalizationPercepts::add_post(int color, float x, float y) {
  if (n_posts >= kMaxPosts) return false;
  posts[n_posts++] = FieldPost{color, x, y};
  return true;
}
bool LocalizationPercepts::add_beacon(int top, int bottom, float x, float y) {
  if (n_beacons >= kMaxBeacons) return false;
  beacons[n_beacons++] = FieldBeacon{top, bottom, x, y};
  return true;
}

void SampleSet::resize(int count) {
  n = count;
  const auto k = static_cast<std::size_t>(count);
  x.assign(k, 0.0);
  y.assign(k, 0.0);
  theta.assign(k, 0.0);
  w.assign(k, count > 0 ? 1.0 / count : 0.0);
  cos_t.assign(k, 1.0);
  sin_t.assign(k, 0.0);
  stuck.assign(k, 0);
}

void SampleSet::sync_trig() {
  for (int i = 0; i < n; ++i) set_pose(i, x[static_cast<std::size_t>(i)], y[static_cast<std::size_t>(i)], theta[static_cast<std::size_t>(i)]);
}

double Rng::normal() {
  if (has_spare) {
    has_spare = false;
    return spare;
  }
  double u, v, r2;
  do {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    r2 = u * u + v * v;
  } while (r2 >= 1.0 || r2 == 0.0);
  const double k = std::sqrt(-2.0 * std::log(r2) / r2);
  spare = v * k;
  has_spare = true;
  return u * k;
}

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0) a += 2.0 * kPi;
  return a - kPi;
}

Pose2 odometry_delta(const Pose2& a, const Pose2& b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return Pose2{c * dx + s * dy, -s * dx + c * dy, wrap_angle(b.theta - a.theta)};
}

Localizer::Localizer(const LocalizationParams& params, const FieldModel& field) : p_(params), f_(field) {}

static bool params_ok(const LocalizationParams& p) {
  const double v[] = {p.trans_per_mm, p.trans_per_rad, p.rot_per_rad, p.rot_per_mm, p.trans_floor, p.rot_floor, p.stuck_share, p.stuck_stay,
                      p.range_sigma_rel, p.range_sigma_min, p.bearing_sigma, p.heading_sigma, p.line_sigma_rel,
                      p.line_sigma_min, p.max_range, p.landmark_max_range, p.outlier, p.off_field, p.grid_mm, p.alpha_short,
                      p.alpha_long, p.reset_gain, p.max_reset, p.reset_floor, p.reset_pos_sigma, p.reset_rot_sigma, p.side_z, p.side_reset, p.side_lost,
                      p.cluster_radius, p.cluster_angle};
  for (double x : v)
    if (!std::isfinite(x) || x < 0) return false;
  return p.samples >= 1 && p.samples <= 100000 && p.line_points >= 1 && p.line_points <= 16 &&
         p.reset_candidates >= 1 && p.stuck_share <= 1 && p.stuck_stay <= 1 && p.side_reset <= 1 && (p.mirror_guard == 0 || p.mirror_guard == 1) && p.reset_candidates <= 64 && p.grid_mm >= 5 && p.outlier < 1 &&
         p.max_reset <= 1 && p.reset_floor <= p.max_reset && p.alpha_short <= 1 && p.alpha_long <= 1 && p.range_sigma_min > 0 &&
         p.bearing_sigma > 0 && p.heading_sigma > 0 && p.line_sigma_min > 0 && p.cluster_radius > 0 &&
         p.cluster_angle > 0;
}

LocalizationStatus Localizer::init() {
  ready_ = false;
  if (!params_ok(p_) || f_.n_segments < 0 || f_.n_segments > FieldModel::kMaxSegments) return LocalizationStatus::BadParams;
  if (!tables_.build(f_, p_.grid_mm)) return LocalizationStatus::BadParams;
  s_.resize(p_.samples);
  scratch_.resize(p_.samples);
  rng_.reseed(p_.seed);
  have_odo_ = false;
  short_avg_ = long_avg_ = 0;
  ready_ = true;
  reset_uniform();
  LocalizationResult sizing;
  estimate_pose(p_, f_, s_, &cells_, &sizing);  // sizes the estimate's grid once, here
  return LocalizationStatus::Ok;
}

void Localizer::reset_to(const Pose2& pose, double pos_sigma, double rot_sigma) {
  for (int i = 0; i < s_.n; ++i) {
    const double x = pose.x + pos_sigma * rng_.normal();
    const double y = pose.y + pos_sigma * rng_.normal();
    s_.set_pose(i, x, y, wrap_angle(pose.theta + rot_sigma * rng_.normal()));
    s_.w[i] = 1.0 / s_.n;
    s_.stuck[i] = 0;
  }
  short_avg_ = long_avg_ = 0;
  lost_ = false;
  side_confirmed_ = true;  // a pose given is a pose known, the right way round
}

void Localizer::reset_uniform() {
  const double hx = f_.half_length + f_.carpet_margin, hy = f_.half_width + f_.carpet_margin;
  for (int i = 0; i < s_.n; ++i) {
    const double x = (2 * rng_.uniform() - 1) * hx;
    const double y = (2 * rng_.uniform() - 1) * hy;
    s_.set_pose(i, x, y, (2 * rng_.uniform() - 1) * kPi);
    s_.w[i] = 1.0 / s_.n;
    s_.stuck[i] = 0;
  }
  short_avg_ = long_avg_ = 0;
  lost_ = true;
  side_confirmed_ = false;
}

LocalizationStatus Localizer::update(const Pose2& odometry, const LocalizationPercepts& obs, LocalizationResult* out) {
  if (!ready_) return LocalizationStatus::NotInitialised;
  if (!std::isfinite(odometry.x) || !std::isfinite(odometry.y) || !std::isfinite(odometry.theta))
    return LocalizationStatus::BadInput;
  LocalizationResult r;
  const Pose2 delta = have_odo_ ? odometry_delta(last_odo_, odometry) : Pose2{};
  last_odo_ = odometry;
  have_odo_ = true;
  motion_update(p_, delta, obs.count() > 0 ? p_.stuck_share : 0.0, &s_, &rng_);
  eval_.prepare(p_, f_, obs);
  r.terms = eval_.terms();
  r.likelihood = sensor_update(p_, f_, tables_, eval_, &s_);
  if (r.terms > 0) {
    // The averages start at the first likelihood seen, so that a filter started at a known pose does
    // not reset at once; one started anywhere expects the best (1) and resets until it finds it.
    if (long_avg_ <= 0) {
      short_avg_ = lost_ ? 0.0 : r.likelihood;
      long_avg_ = lost_ ? 1.0 : r.likelihood;
      lost_ = false;
    }
    short_avg_ += p_.alpha_short * (r.likelihood - short_avg_);
    long_avg_ += p_.alpha_long * (r.likelihood - long_avg_);
  }
  // The estimate is taken from the weighted samples, before resampling adds its own noise.
  estimate_pose(p_, f_, s_, &cells_, &r);
  // Which way round: the coloured landmarks of this frame confirm the estimate's side of the mirror image
  // when most of them are where it predicts them, and withdraw the confirmation when most are not (a
  // kidnap, or a filter settled on the mirror image); a tie changes nothing.
  bool colours_disagree = false;
  if (eval_.coloured() > 0) {
    const int agree = eval_.coloured_agreeing(r.pose, p_.side_z);
    if (2 * agree > eval_.coloured()) side_confirmed_ = true;
    colours_disagree = 2 * agree < eval_.coloured();
    if (colours_disagree) side_confirmed_ = false;
  }
  if (r.terms > 0 && r.likelihood < p_.side_lost * long_avg_) side_confirmed_ = false;
  r.side_confirmed = side_confirmed_;
  if (r.terms > 0) {
    resample_low_variance(&s_, &scratch_, &rng_);
    if (p_.resetting && long_avg_ > 0) {
      double share = p_.reset_gain * (1.0 - short_avg_ / long_avg_);
      // The floor is there to leave the field's mirror image, which only a beacon or a goal post can
      // tell apart: with symmetric percepts alone (lines, corners, the circle) it would only seed
      // mirror-image clusters that outweigh a true one drifting on odometry (a blocked robot).
      const double floor = colours_disagree ? std::max(p_.reset_floor, p_.side_reset)
                           : (obs.n_beacons + obs.n_posts) > 0 ? p_.reset_floor : 0.0;
      share = share < floor ? floor : share > p_.max_reset ? p_.max_reset : share;
      const int count = static_cast<int>(share * s_.n + 0.5);
      const double facing = r.pose.theta;
      if (count > 0)
        r.resets = sensor_reset(p_, f_, tables_, obs, eval_, count, &s_, &rng_, p_.mirror_guard && side_confirmed_ ? &facing : nullptr);
    }
  }
  r.short_avg = short_avg_;
  r.long_avg = long_avg_;
  if (out) *out = r;
  return LocalizationStatus::Ok;
}

}  // namespace cmdash
