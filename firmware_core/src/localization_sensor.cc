// Sensor update: the likelihood of one frame's percepts seen from each sample's pose.
//
// Every measurement is in the robot frame, as the vision reports it, and is compared with what the field
// model predicts from the sample's pose:
//   - a seen line: points along it, mapped to the field; the distance to the nearest model line of the
//     same orientation (the field's lines all run along x or along y; the centre circle counts for
//     both), from LineDistanceTables; sigma max(line_sigma_min, line_sigma_rel * range);
//   - corners (each only against model corners of its type), the centre circle, goal posts (against
//     the two posts of their goal's colour) and beacons (identified by their bands): range and bearing,
//     range sigma max(range_sigma_min, range_sigma_rel * range), bearing sigma bearing_sigma, and for
//     corners and the circle their direction (heading_sigma; the circle's and an X's modulo pi).
// A ground point's distance error grows with its range (a pixel covers more ground further away), its
// bearing error does not. Each term is a mixture outlier + (1 - outlier) * gaussian, so a false line
// or a misread landmark costs a bounded factor.
#include <algorithm>
#include <cmath>

#include "cmdash/localization.h"

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;

// wrap_angle for the small multiples of 2 pi a heading difference can be off by.
inline double fast_wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a <= -kPi) a += 2 * kPi;
  return a;
}

double clamp_sigma(double min_sigma, double rel, double range) { return std::max(min_sigma, rel * range); }

// The model point (and heading) of candidate j of a landmark's kind; false when it does not apply.
bool model_point(const FieldModel& f, int kind, char type, int j, double* x, double* y, double* heading) {
  switch (kind) {
    case 0:
      if (f.corners[j].type != type) return false;
      *x = f.corners[j].x, *y = f.corners[j].y, *heading = f.corners[j].heading;
      return true;
    case 1:
      *x = 0, *y = 0, *heading = kPi / 2;
      return true;
    case 2:
      if (f.posts[j].color != static_cast<int>(type)) return false;
      *x = f.posts[j].x, *y = f.posts[j].y, *heading = 0;
      return true;
    default:
      *x = f.beacons[j].x, *y = f.beacons[j].y, *heading = 0;
      return true;
  }
}

}  // namespace

bool PerceptEvaluator::add_mark(const LocalizationParams& p, double x, double y, double heading, int kind, int first,
                                int last, bool half_turn, char type) {
  const double r = std::hypot(x, y);
  if (!(r <= p.max_range) || first >= last || n_marks_ >= kMaxLandmarks) return false;
  const double ux = r > 0 ? x / r : 1.0, uy = r > 0 ? y / r : 0.0;
  marks_[n_marks_++] = Landmark{x, y, ux, uy, 1.0 / clamp_sigma(p.range_sigma_min, p.range_sigma_rel, r),
                                1.0 / (std::max(r, p.range_sigma_min) * p.bearing_sigma), heading, kind, first, last,
                                half_turn, type};
  return true;
}

void PerceptEvaluator::prepare(const LocalizationParams& p, const FieldModel& f, const LocalizationPercepts& obs) {
  if (mixture_outlier_ != p.outlier) {
    for (int k = 0; k < kMixtureSize; ++k)
      mixture_[k] = p.outlier + (1.0 - p.outlier) * std::exp(-0.5 * (k + 0.5) * (kMaxZ2 / kMixtureSize));
    mixture_outlier_ = p.outlier;
  }
  n_points_ = n_marks_ = 0;
  for (int i = 0; i < obs.n_lines; ++i) {
    const FieldSegment& l = obs.lines[i];
    const double dir = std::atan2(l.y2 - l.y1, l.x2 - l.x1);
    for (int k = 0; k < p.line_points && n_points_ < kMaxPoints; ++k) {
      const double t = (k + 0.5) / p.line_points;
      const double x = l.x1 + t * (l.x2 - l.x1), y = l.y1 + t * (l.y2 - l.y1);
      const double r = std::hypot(x, y);
      if (!(r <= p.max_range)) continue;
      points_[n_points_++] = LinePoint{x, y, 1.0 / clamp_sigma(p.line_sigma_min, p.line_sigma_rel, r), std::cos(dir),
                                       std::sin(dir)};
    }
  }
  for (int i = 0; i < obs.n_corners; ++i) {
    const FieldCorner& c = obs.corners[i];
    add_mark(p, c.x, c.y, c.heading, 0, 0, f.n_corners, c.type == 'X', c.type);
  }
  if (obs.has_circle) add_mark(p, obs.circle_x, obs.circle_y, obs.circle_heading, 1, 0, 1, true, 'C');
  for (int i = 0; i < obs.n_posts; ++i)
    add_mark(p, obs.posts[i].x, obs.posts[i].y, 0, 2, 0, f.n_posts, false, static_cast<char>(obs.posts[i].color));
  for (int i = 0; i < obs.n_beacons; ++i) {
    const FieldBeacon& b = obs.beacons[i];
    for (int j = 0; j < f.n_beacons; ++j)
      if (f.beacons[j].top == b.top && f.beacons[j].bottom == b.bottom) {
        add_mark(p, b.x, b.y, 0, 3, j, j + 1, false, 'B');
        break;
      }
  }
}

double PerceptEvaluator::likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                                    const Pose2& pose) const {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  double lik = f.on_carpet(pose.x, pose.y) ? 1.0 : p.off_field;
  for (int i = 0; i < n_points_; ++i) {
    const LinePoint& q = points_[i];
    const double fx = pose.x + c * q.x - s * q.y, fy = pose.y + s * q.x + c * q.y;
    // The seen line's direction on the field: along x or along y.
    const double ca = q.dir_c * c - q.dir_s * s, sa = q.dir_s * c + q.dir_c * s;
    const int axis = std::fabs(ca) >= std::fabs(sa) ? 0 : 1;
    const double z = t.distance(axis, fx, fy) * q.inv_sigma;
    lik *= mixture(z * z);
  }
  // Point landmarks: the predicted robot-frame point against the seen one, the difference split along
  // the line of sight (range error) and across it (bearing error times range): no trigonometry per candidate.
  const double inv_h = 1.0 / p.heading_sigma;
  for (int i = 0; i < n_marks_; ++i) {
    const Landmark& m = marks_[i];
    double best = 1e300;
    for (int j = m.first; j < m.last; ++j) {
      double mx, my, mh;
      if (!model_point(f, m.kind, m.type, j, &mx, &my, &mh)) continue;
      const double dx = mx - pose.x, dy = my - pose.y;
      const double ex = c * dx + s * dy - m.x, ey = -s * dx + c * dy - m.y;
      const double zr = (ex * m.ux + ey * m.uy) * m.inv_range_sigma;
      const double zb = (ey * m.ux - ex * m.uy) * m.inv_across_sigma;
      double z2 = zr * zr + zb * zb;
      if (m.kind <= 1 && z2 < best) {
        double dh = mh - pose.theta - m.heading;
        dh = m.half_turn ? 0.5 * fast_wrap(2.0 * dh) : fast_wrap(dh);
        z2 += dh * dh * inv_h * inv_h;
      }
      best = std::min(best, z2);
    }
    lik *= mixture(best);
  }
  return lik;
}

bool LineDistanceTables::build(const FieldModel& f, double grid_mm) {
  if (!(grid_mm >= 5)) return false;
  cell_ = grid_mm;
  inv_cell_ = 1.0 / grid_mm;
  x0_ = -(f.half_length + f.carpet_margin + 200.0);
  y0_ = -(f.half_width + f.carpet_margin + 200.0);
  nx_ = static_cast<int>(std::ceil(-2 * x0_ / cell_)) + 1;
  ny_ = static_cast<int>(std::ceil(-2 * y0_ / cell_)) + 1;
  for (int axis = 0; axis < 2; ++axis) {
    table_[axis].assign(static_cast<std::size_t>(nx_) * ny_, 0);
    for (int iy = 0; iy < ny_; ++iy)
      for (int ix = 0; ix < nx_; ++ix) {
        const double x = x0_ + ix * cell_, y = y0_ + iy * cell_;
        double best = std::fabs(std::hypot(x, y) - f.circle_radius);
        for (int k = 0; k < f.n_segments; ++k) {
          const FieldSegment& g = f.segments[k];
          const double dx = g.x2 - g.x1, dy = g.y2 - g.y1;
          if ((std::fabs(dx) >= std::fabs(dy) ? 0 : 1) != axis) continue;
          const double len2 = dx * dx + dy * dy;
          double u = len2 > 0 ? ((x - g.x1) * dx + (y - g.y1) * dy) / len2 : 0;
          u = std::min(1.0, std::max(0.0, u));
          best = std::min(best, std::hypot(x - g.x1 - u * dx, y - g.y1 - u * dy));
        }
        table_[axis][static_cast<std::size_t>(iy) * nx_ + ix] = static_cast<std::uint16_t>(std::min(best + 0.5, 65535.0));
      }
  }
  return true;
}

float LineDistanceTables::distance(int axis, double x, double y) const {
  int ix = static_cast<int>((x - x0_) * inv_cell_ + 0.5), iy = static_cast<int>((y - y0_) * inv_cell_ + 0.5);
  ix = std::min(std::max(ix, 0), nx_ - 1);
  iy = std::min(std::max(iy, 0), ny_ - 1);
  return table_[axis & 1][static_cast<std::size_t>(iy) * nx_ + ix];
}

double percept_log_likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                              const LocalizationPercepts& obs, const Pose2& pose, int* terms) {
  PerceptEvaluator eval;
  eval.prepare(p, f, obs);
  if (terms) *terms = eval.terms();
  return std::log(eval.likelihood(p, f, t, pose));
}

double sensor_update(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                     const PerceptEvaluator& eval, SampleSet* s) {
  const int n_terms = eval.terms();
  if (n_terms == 0 || s->n == 0) return 0.0;
  double total = 0, mean_term = 0;
  for (int i = 0; i < s->n; ++i) {
    const double lik = eval.likelihood(p, f, t, Pose2{s->x[i], s->y[i], s->theta[i]});
    s->w[i] = lik;
    total += lik;
    mean_term += std::exp(std::log(std::max(lik, 1e-300)) / n_terms);
  }
  for (int i = 0; i < s->n; ++i) s->w[i] = total > 0 ? s->w[i] / total : 1.0 / s->n;
  return mean_term / s->n;
}

}  // namespace cmdash
