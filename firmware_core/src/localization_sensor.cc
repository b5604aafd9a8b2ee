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

double clamp_sigma(double min_sigma, double rel, double range) { return std::max(min_sigma, rel * range); }

}  // namespace

void PerceptEvaluator::add_candidate(double x, double y, double heading) {
  if (n_cand_ < kMaxCandidates) cand_[n_cand_++] = Candidate{x, y, heading};
}

// Adds the landmark whose candidates were added since the last mark (dropped when out of range or
// without candidates).
void PerceptEvaluator::add_mark(const LocalizationParams& p, double x, double y, double heading, bool oriented,
                                bool half_turn, bool coloured) {
  const int first = n_marks_ > 0 ? marks_[n_marks_ - 1].last : 0;
  const double r = std::hypot(x, y);
  if (!(r <= (coloured ? p.landmark_max_range : p.max_range)) || first >= n_cand_ || n_marks_ >= kMaxLandmarks) {
    n_cand_ = first;
    return;
  }
  const double ux = r > 0 ? x / r : 1.0, uy = r > 0 ? y / r : 0.0;
  marks_[n_marks_++] = Landmark{x, y, ux, uy, 1.0 / clamp_sigma(p.range_sigma_min, p.range_sigma_rel, r),
                                1.0 / (std::max(r, p.range_sigma_min) * p.bearing_sigma), heading, first, n_cand_,
                                oriented, half_turn, coloured};
  n_coloured_ += coloured ? 1 : 0;
}

// Everything that does not depend on the sample's pose, once per frame: line points and their sigmas
// grouped by line (a line's orientation on the field is decided once per line), and each landmark's
// model candidates (a corner's of its type, a post's of its goal's colour, a beacon's by its bands).
void PerceptEvaluator::prepare(const LocalizationParams& p, const FieldModel& f, const LocalizationPercepts& obs) {
  if (mixture_outlier_ != p.outlier) {
    for (int k = 0; k < kMixtureSize; ++k)
      mixture_[k] = p.outlier + (1.0 - p.outlier) * std::exp(-0.5 * (k + 0.5) * (kMaxZ2 / kMixtureSize));
    mixture_outlier_ = p.outlier;
  }
  n_lines_ = n_points_ = n_marks_ = n_cand_ = n_coloured_ = 0;
  for (int i = 0; i < obs.n_lines; ++i) {
    const FieldSegment& l = obs.lines[i];
    SeenLine& line = lines_[n_lines_];
    line = SeenLine{l.x1, l.y1, l.x2 - l.x1, l.y2 - l.y1, n_points_, n_points_};
    for (int k = 0; k < p.line_points && n_points_ < kMaxPoints; ++k) {
      const double t = (k + 0.5) / p.line_points;
      const double x = l.x1 + t * (l.x2 - l.x1), y = l.y1 + t * (l.y2 - l.y1);
      const double r = std::hypot(x, y);
      if (!(r <= p.max_range)) continue;
      points_[n_points_++] = LinePoint{t, 1.0 / clamp_sigma(p.line_sigma_min, p.line_sigma_rel, r)};
    }
    line.last = n_points_;
    if (line.last > line.first) ++n_lines_;
  }
  for (int i = 0; i < obs.n_corners; ++i) {
    const FieldCorner& c = obs.corners[i];
    for (int j = 0; j < f.n_corners; ++j)
      if (f.corners[j].type == c.type) add_candidate(f.corners[j].x, f.corners[j].y, f.corners[j].heading);
    add_mark(p, c.x, c.y, c.heading, true, c.type == 'X', false);
  }
  if (obs.has_circle) {
    add_candidate(0, 0, kPi / 2);
    add_mark(p, obs.circle_x, obs.circle_y, obs.circle_heading, true, true, false);
  }
  for (int i = 0; i < obs.n_posts; ++i) {
    for (int j = 0; j < f.n_posts; ++j)
      if (f.posts[j].color == obs.posts[i].color) add_candidate(f.posts[j].x, f.posts[j].y, 0);
    add_mark(p, obs.posts[i].x, obs.posts[i].y, 0, false, false, true);
  }
  for (int i = 0; i < obs.n_beacons; ++i) {
    const FieldBeacon& b = obs.beacons[i];
    for (int j = 0; j < f.n_beacons; ++j)
      if (f.beacons[j].top == b.top && f.beacons[j].bottom == b.bottom) {
        add_candidate(f.beacons[j].x, f.beacons[j].y, 0);
        break;
      }
    add_mark(p, b.x, b.y, 0, false, false, true);
  }
}

// Point landmarks are compared in the field frame: the seen point and its line of sight mapped to the
// field once, then each candidate's difference split along the line of sight (range error) and across it
// (bearing error times range), a rotation per landmark instead of one per candidate.
// Most candidates are far off (a corner of the same type elsewhere on the field): their range error alone
// exceeds the best so far, and they are dropped before the bearing and the heading are computed. Beyond
// `cap` (the mixture's table end) every error gives the same likelihood, so the search starts there.
inline double PerceptEvaluator::best_z2(const Landmark& m, const Pose2& pose, double c, double s, double inv_h2,
                                        double cap) const {
  const double fx = pose.x + c * m.x - s * m.y, fy = pose.y + s * m.x + c * m.y;
  const double vx = c * m.ux - s * m.uy, vy = s * m.ux + c * m.uy;
  double best = cap;
  for (int j = m.first; j < m.last; ++j) {
    const Candidate& q = cand_[j];
    const double ex = q.x - fx, ey = q.y - fy;
    const double zr = (ex * vx + ey * vy) * m.inv_range_sigma;
    double z2 = zr * zr;
    if (z2 >= best) continue;
    const double zb = (ey * vx - ex * vy) * m.inv_across_sigma;
    z2 += zb * zb;
    if (m.oriented && z2 < best) {
      double dh = q.heading - pose.theta - m.heading;
      dh = m.half_turn ? 0.5 * wrap_near(2.0 * dh) : wrap_near(dh);
      z2 += dh * dh * inv_h2;
    }
    best = std::min(best, z2);
  }
  return best;
}

double PerceptEvaluator::likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                                    const Pose2& pose) const {
  return likelihood(p, f, t, pose, std::cos(pose.theta), std::sin(pose.theta));
}

double PerceptEvaluator::likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                                    const Pose2& pose, double c, double s) const {
  double lik = f.on_carpet(pose.x, pose.y) ? 1.0 : p.off_field;
  for (int k = 0; k < n_lines_; ++k) {
    const SeenLine& l = lines_[k];
    // The line mapped to the field once (its first end and its vector); its points are a + t d, two
    // multiply-adds each instead of a rotation each. Its direction on the field: along x or along y.
    const double ax = pose.x + c * l.ax - s * l.ay, ay = pose.y + s * l.ax + c * l.ay;
    const double dx = c * l.dx - s * l.dy, dy = s * l.dx + c * l.dy;
    const int axis = std::fabs(dx) >= std::fabs(dy) ? 0 : 1;
    // One term per seen line, not per point: a false line is one error, and its points' errors are not
    // independent (point terms made a false line cost outlier^line_points, which let one false line
    // outweigh every landmark).
    double z2 = 0;
    for (int i = l.first; i < l.last; ++i) {
      const LinePoint& q = points_[i];
      const double z = t.distance(axis, ax + q.t * dx, ay + q.t * dy) * q.inv_sigma;
      z2 += z * z;
    }
    lik *= mixture(z2);
  }
  const double inv_h2 = 1.0 / (p.heading_sigma * p.heading_sigma);
  for (int i = 0; i < n_marks_; ++i) lik *= mixture(best_z2(marks_[i], pose, c, s, inv_h2, kMaxZ2));
  return lik;
}

int PerceptEvaluator::coloured_agreeing(const Pose2& pose, double z_max) const {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double z2_max = z_max * z_max;
  int n = 0;
  for (int i = 0; i < n_marks_; ++i)
    if (marks_[i].coloured && best_z2(marks_[i], pose, c, s, 0.0, z2_max + 1.0) <= z2_max) ++n;
  return n;
}

namespace {

// Distance from (x, y) to the nearest model line along `axis` (or the centre circle), mm.
double nearest_line(const FieldModel& f, int axis, double x, double y) {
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
  return best;
}

// Whether every segment's mirror images about the x and the y axis are segments of the model too.
bool symmetric(const FieldModel& f) {
  auto has = [&](double x1, double y1, double x2, double y2) {
    for (int k = 0; k < f.n_segments; ++k) {
      const FieldSegment& g = f.segments[k];
      const double e1 = std::fabs(g.x1 - x1) + std::fabs(g.y1 - y1) + std::fabs(g.x2 - x2) + std::fabs(g.y2 - y2);
      const double e2 = std::fabs(g.x1 - x2) + std::fabs(g.y1 - y2) + std::fabs(g.x2 - x1) + std::fabs(g.y2 - y1);
      if (std::min(e1, e2) < 1.0) return true;
    }
    return false;
  };
  for (int k = 0; k < f.n_segments; ++k) {
    const FieldSegment& g = f.segments[k];
    if (!has(-g.x1, g.y1, -g.x2, g.y2) || !has(g.x1, -g.y1, g.x2, -g.y2)) return false;
  }
  return true;
}

}  // namespace

bool LineDistanceTables::build(const FieldModel& f, double grid_mm) {
  if (!(grid_mm >= 5)) return false;
  cell_ = grid_mm;
  inv_cell_ = 1.0 / grid_mm;
  quadrant_ = symmetric(f);
  const double hx = f.half_length + f.carpet_margin + 200.0, hy = f.half_width + f.carpet_margin + 200.0;
  x0_ = quadrant_ ? 0.0 : -hx;
  y0_ = quadrant_ ? 0.0 : -hy;
  nx_ = static_cast<int>(std::ceil((hx - x0_) / cell_)) + 1;
  ny_ = static_cast<int>(std::ceil((hy - y0_) / cell_)) + 1;
  for (int axis = 0; axis < 2; ++axis) {
    table_[axis].assign(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_), 0);
    for (int iy = 0; iy < ny_; ++iy)
      for (int ix = 0; ix < nx_; ++ix) {
        const double d = nearest_line(f, axis, x0_ + ix * cell_, y0_ + iy * cell_);
        table_[axis][static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(ix)] =
            static_cast<std::uint16_t>(std::min(d + 0.5, 65535.0));
      }
  }
  return true;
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
    const auto k = static_cast<std::size_t>(i);
    const double lik = eval.likelihood(p, f, t, Pose2{s->x[k], s->y[k], s->theta[k]}, s->cos_t[k], s->sin_t[k]);
    s->w[i] = lik;
    total += lik;
    mean_term += std::exp(std::log(std::max(lik, 1e-300)) / n_terms);
  }
  for (int i = 0; i < s->n; ++i) s->w[i] = total > 0 ? s->w[i] / total : 1.0 / s->n;
  return mean_term / s->n;
}

}  // namespace cmdash
