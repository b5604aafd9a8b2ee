// Monte Carlo localization with sensor resetting (CMDash'05 report, section 3; Lenser and Veloso's
// Sensor Resetting Localization).
//
//   odometry difference --(motion update: each sample moves by it, with noise proportional to it)
//   percepts --(sensor update: a robot-frame measurement model per percept kind, against FieldModel)
//   weights --(short- and long-term averages of the per-percept likelihood)
//           --(low-variance resampling)
//           --(sensor resetting: when the short-term average falls below the long-term one, that share
//              of the samples is replaced by poses the current percepts imply)
//   samples --(estimate: weighted mean and covariance of the best cluster)--> pose, cov
//
// Steps, one file each: localization_motion.cc, localization_sensor.cc, localization_resample.cc,
// localization_reset.cc, localization_estimate.cc; localization.cc runs them in that order.
// Units: mm and rad; percepts in the robot frame (x forward, y left), poses in the field frame.
// Every buffer is sized in init(); update() allocates nothing and throws nothing. docs/localization.md
// describes the models and their parameters.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "cmdash/field.h"

namespace cmdash {

struct Pose2 {
  double x = 0, y = 0, theta = 0;  // mm, mm, rad
};

struct LocalizationParams {
  int samples = 200;
  // Motion update: sigma of the error per update, proportional to the motion since the last frame.
  double trans_per_mm = 0.10;     // mm of position error per mm travelled
  double trans_per_rad = 30.0;    // mm per rad turned
  double rot_per_rad = 0.10;      // rad of heading error per rad turned
  double rot_per_mm = 0.0004;     // rad per mm travelled
  double trans_floor = 4.0;       // mm per update even standing still (pushes, slip)
  double rot_floor = 0.006;       // rad per update
  double stuck_share = 0.1;       // chance per update with percepts that a sample becomes stuck: it no longer
                                  // takes the odometry's motion (only the floor's noise). A robot whose legs
                                  // push against another robot counts steps that do not move it, turns too
  double stuck_stay = 0.8;        // chance per update that a stuck sample stays stuck: being blocked lasts
                                  // (a fresh draw each update let the samples lag only one frame's motion)
  // Sensor models (robot frame). Point landmarks: range error sigma = max(min, rel * range), bearing
  // sigma; lines: the distance of points of the seen line to the model's nearest line of the same
  // orientation, sigma = max(min, rel * range).
  double range_sigma_rel = 0.15;
  double range_sigma_min = 60.0;   // mm
  double bearing_sigma = 0.10;     // rad
  double heading_sigma = 0.30;     // rad, a corner's or the circle's direction
  double line_sigma_rel = 0.06;
  double line_sigma_min = 50.0;    // mm
  double max_range = 3500.0;       // mm; lines, corners and the circle further away are not used
  double landmark_max_range = 8000.0;  // mm; the same for goal posts and beacons: identified by their colours,
                                   // one far away still says where the robot is (its range sigma grows with
                                   // the range); dropping them at max_range left kidnapped robots that saw a
                                   // beacon 3.7-4 m away lost for 2 s (dev run 402). The landmark stage's own limit
  int line_points = 4;             // points taken along each seen line
  double outlier = 0.15;           // each term is outlier + (1 - outlier) * gaussian: a false percept
                                   // costs a bounded factor instead of killing the true pose
  double off_field = 0.02;         // likelihood factor of a sample off the carpet
  double grid_mm = 20.0;           // cell of the line distance tables
  // Sensor resetting.
  int resetting = 1;               // 0: off (plain MCL)
  double alpha_short = 0.25;       // rates of the short- and long-term likelihood averages
  double alpha_long = 0.03;
  double reset_gain = 1.0;         // share replaced = gain * (1 - short / long), at most max_reset
  double max_reset = 0.5;
  double reset_floor = 0.0;        // share replaced at least in every update that sees a beacon or a goal post
                                   // (0: only what 1 - short / long says, the report's rule). 0.02 was there
                                   // for a filter settled on the mirror image, which side_reset handles now;
                                   // on dev runs it let blocked robots jump (largest blocked error 1.9 m
                                   // with it, 0.4 m without, kidnap recovery the same)
  int reset_candidates = 6;        // poses drawn per replaced sample; the likeliest is kept
  int mirror_guard = 1;            // 1: while the coloured landmarks last seen agreed with the estimate, a
                                   // pose drawn from a corner or the centre circle (which the field's mirror
                                   // image sees the same) is taken on the side of the estimate's heading
                                   // (within 90 degrees): only a beacon or a goal post turns the estimate
                                   // round. 0: either side, at random
  double side_z = 3.0;             // sigmas within which a coloured landmark agrees with the estimate
  double side_lost = 0.5;          // a frame whose likelihood falls below this share of the long-term average
                                   // withdraws the side's confirmation too (a kidnap: lost, either way round)
  double side_reset = 0.3;         // share replaced at least in a frame whose coloured landmarks mostly
                                   // disagree with the estimate: one such term costs only a factor
                                   // 1 / outlier among many that fit (the mirror image fits every line),
                                   // so the mean likelihood hardly drops; the colours say it is lost
  double reset_pos_sigma = 60.0;   // mm, noise on a drawn pose
  double reset_rot_sigma = 0.06;   // rad
  // Estimate.
  double cluster_radius = 350.0;   // mm
  double cluster_angle = 0.5;      // rad
  std::uint64_t seed = 1;
};

// What the vision saw in one frame, robot frame (mm, rad). Fixed capacity; what does not fit is dropped.
struct LocalizationPercepts {
  static constexpr int kMaxLines = 32, kMaxCorners = 16, kMaxPosts = 8, kMaxBeacons = 8;
  int n_lines = 0;
  FieldSegment lines[kMaxLines];
  int n_corners = 0;
  FieldCorner corners[kMaxCorners];  // heading in the robot frame
  bool has_circle = false;
  float circle_x = 0, circle_y = 0, circle_heading = 0;  // heading of the halfway line, modulo pi
  int n_posts = 0;
  FieldPost posts[kMaxPosts];        // colour of its goal, ground point
  int n_beacons = 0;
  FieldBeacon beacons[kMaxBeacons];  // band colours, ground point under its axis

  int count() const { return n_lines + n_corners + (has_circle ? 1 : 0) + n_posts + n_beacons; }
  bool add_line(float x1, float y1, float x2, float y2);
  bool add_corner(char type, float x, float y, float heading);
  bool add_post(int color, float x, float y);
  bool add_beacon(int top, int bottom, float x, float y);
};

struct LocalizationResult {
  Pose2 pose;
  double cov[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};  // x, y, theta (mm^2, mm rad, rad^2)
  int resets = 0;            // samples replaced by sensor resetting in this update
  int terms = 0;             // measurement terms used (one per seen line, one per landmark)
  int cluster = 0;           // samples in the best cluster
  double likelihood = 0;     // mean per-term likelihood of this update (0 without percepts)
  double short_avg = 0, long_avg = 0;
  bool side_confirmed = false;  // the estimate's side of the field's mirror image agrees with the coloured
                                // landmarks last seen (the mirror guard applies)
};

enum class LocalizationStatus { Ok = 0, NotInitialised, BadParams, BadInput };
const char* localization_status_name(LocalizationStatus s);

// The sample set, structure of arrays; weights normalised to sum 1 after the sensor update.
struct SampleSet {
  int n = 0;
  std::vector<double> x, y, theta, w;
  // cos and sin of each theta, kept with it by every step that sets a heading (the motion update, resampling,
  // resetting, the starts): the motion update, the sensor update and the estimate all need them, and
  // computing them once per sample and frame instead of in each took sin/cos from 14 % of an update to 3 %.
  std::vector<double> cos_t, sin_t;
  std::vector<unsigned char> stuck;  // 1: the sample's robot is not moving, whatever odometry says
  void resize(int count);
  void set_pose(int i, double px, double py, double ptheta) {
    const auto k = static_cast<std::size_t>(i);
    x[k] = px, y[k] = py, theta[k] = ptheta, cos_t[k] = std::cos(ptheta), sin_t[k] = std::sin(ptheta);
  }
  void sync_trig();  // recomputes cos_t, sin_t from theta (after setting theta directly, as tests do)
};

// A small deterministic generator (xorshift64*), so that a run's estimates are reproducible.
struct Rng {
  std::uint64_t s = 0x9E3779B97F4A7C15ull;
  explicit Rng(std::uint64_t seed = 1) { reseed(seed); }
  void reseed(std::uint64_t seed) {
    s = seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
    if (!s) s = 1;
    has_spare = false;
  }
  std::uint64_t next() {
    s ^= s >> 12;
    s ^= s << 25;
    s ^= s >> 27;
    return s * 0x2545F4914F6CDD1Dull;
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  // Marsaglia's polar method: two normals per accepted pair, the second kept for the next call (starting
  // poses and reset draws; the motion update draws its noise from a quantile table, localization_motion.cc).
  double normal();
  bool has_spare = false;
  double spare = 0;
};

// Distance (mm) from a field point to the nearest model line running along x (axis 0) or along y
// (axis 1); the centre circle counts for both. Tables of grid_mm cells over the carpet, built once. A
// field whose lines are symmetric about both axes (the 2005 field is) keeps only the quadrant x, y >= 0
// and looks up |x|, |y|: a quarter of the memory, so the per-point lookups stay in the cache.
class LineDistanceTables {
 public:
  bool build(const FieldModel& field, double grid_mm);
  bool quadrant() const { return quadrant_; }
  // Inline: it is called for every line point of every sample (a call per lookup was a tenth of an update).
  float distance(int axis, double x, double y) const {
    if (quadrant_) x = std::fabs(x), y = std::fabs(y);
    int ix = static_cast<int>((x - x0_) * inv_cell_ + 0.5), iy = static_cast<int>((y - y0_) * inv_cell_ + 0.5);
    ix = ix < 0 ? 0 : ix >= nx_ ? nx_ - 1 : ix;
    iy = iy < 0 ? 0 : iy >= ny_ ? ny_ - 1 : iy;
    return table_[axis & 1][static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(ix)];
  }
  std::size_t bytes() const { return table_[0].size() * sizeof(std::uint16_t) * 2; }

 private:
  double x0_ = 0, y0_ = 0, cell_ = 20, inv_cell_ = 0.05;
  int nx_ = 0, ny_ = 0;
  bool quadrant_ = false;
  std::vector<std::uint16_t> table_[2];
};

// --- the steps (free functions, for tests and tools) ---

// Wraps an angle to (-pi, pi].
double wrap_angle(double a);
// The same for an angle within a few turns of the range (a heading plus a step): no fmod.
inline double wrap_near(double a) {
  constexpr double kTwoPi = 6.283185307179586476925;
  while (a > 0.5 * kTwoPi) a -= kTwoPi;
  while (a <= -0.5 * kTwoPi) a += kTwoPi;
  return a;
}
// The motion from odometry pose a to b, in a's robot frame (dx, dy, dtheta).
Pose2 odometry_delta(const Pose2& a, const Pose2& b);
// Moves every sample by `delta` (robot frame) with noise proportional to it, except the stuck ones, which
// stay where they were (localization_motion.cc). A moving sample becomes stuck with chance `stuck_share`,
// a stuck one stays so with chance p.stuck_stay. The Localizer passes p.stuck_share in frames with
// percepts and 0 in frames without: with nothing to test it against, a new stuck hypothesis would only
// drag the estimate towards standing still.
void motion_update(const LocalizationParams& p, const Pose2& delta, double stuck_share, SampleSet* s, Rng* rng);
// One frame's percepts prepared for evaluation at many poses: the robot-frame values that do not depend
// on the pose (line points, ranges, bearings, sigmas), computed once per frame (localization_sensor.cc).
class PerceptEvaluator {
 public:
  static constexpr int kMaxPoints = LocalizationPercepts::kMaxLines * 16;
  static constexpr int kMaxLandmarks = LocalizationPercepts::kMaxCorners + 1 + LocalizationPercepts::kMaxPosts +
                                       LocalizationPercepts::kMaxBeacons;
  static constexpr int kMaxCandidates = kMaxLandmarks * FieldModel::kMaxCorners;
  void prepare(const LocalizationParams& p, const FieldModel& f, const LocalizationPercepts& obs);
  int terms() const { return n_lines_ + n_marks_; }  // one per seen line, one per landmark
  // The product of every term's mixture likelihood at `pose` (linear; at least outlier^terms).
  double likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                    const Pose2& pose) const;
  // The same with the heading's cosine c and sine s given (a sample's, from SampleSet::cos_t, sin_t).
  double likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t, const Pose2& pose,
                    double c, double s) const;
  // The coloured landmarks (goal posts, beacons) of the frame, and how many of them lie within
  // `z_max` sigmas of where the field model puts them seen from `pose`: the percepts that tell the
  // field from its mirror image.
  int coloured() const { return n_coloured_; }
  int coloured_agreeing(const Pose2& pose, double z_max) const;

 private:
  struct SeenLine {
    double ax, ay, dx, dy;  // its first end and the vector to its other end, robot frame (mm)
    int first, last;        // its points [first, last)
  };
  struct LinePoint {
    double t, inv_sigma;  // where along its line (a + t d), 1 / sigma (1 / mm)
  };
  struct Landmark {
    double x, y;                 // robot frame, mm
    double ux, uy;               // unit vector towards it
    double inv_range_sigma;      // 1 / range sigma
    double inv_across_sigma;     // 1 / (range * bearing sigma): the bearing error as a distance across
    double heading;              // robot frame
    int first, last;             // its model candidates [first, last) in cand_
    bool oriented;               // corners and the circle: their direction counts too
    bool half_turn;              // heading modulo pi
    bool coloured;               // a goal post or a beacon
  };
  struct Candidate {
    double x, y, heading;  // a model point of the landmark's kind (and type or colour), field frame
  };
  void add_mark(const LocalizationParams& p, double x, double y, double heading, bool oriented, bool half_turn,
                bool coloured);
  // The smallest squared normalised error of landmark m over its candidates, seen from the pose whose
  // heading's cosine and sine are c, s, or `cap` when none is below it (a candidate is dropped as soon as
  // its range error alone reaches the best so far).
  double best_z2(const Landmark& m, const Pose2& pose, double c, double s, double inv_h2, double cap) const;
  void add_candidate(double x, double y, double heading);
  // outlier + (1 - outlier) * exp(-z^2 / 2) tabulated over z^2 in [0, kMaxZ2): the per-term exp was a
  // sixth of an update. Built on the first prepare() and again only when `outlier` changes.
  static constexpr int kMixtureSize = 1024;
  static constexpr double kMaxZ2 = 40.0;
  double mixture(double z2) const {
    return z2 < kMaxZ2 ? mixture_[static_cast<int>(z2 * (kMixtureSize / kMaxZ2))] : mixture_outlier_;
  }
  double mixture_[kMixtureSize] = {};
  double mixture_outlier_ = -1;  // the outlier share the table was built for (-1: not built)
  int n_lines_ = 0, n_points_ = 0, n_marks_ = 0, n_cand_ = 0, n_coloured_ = 0;
  SeenLine lines_[LocalizationPercepts::kMaxLines];
  LinePoint points_[kMaxPoints];
  Landmark marks_[kMaxLandmarks];
  Candidate cand_[kMaxCandidates];
};

// Log-likelihood of the percepts seen from `pose`, and the number of terms (a convenience for tests).
double percept_log_likelihood(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                              const LocalizationPercepts& obs, const Pose2& pose, int* terms);
// Weights every sample by the prepared percepts; returns the mean per-term likelihood (0 when no terms).
double sensor_update(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                     const PerceptEvaluator& obs, SampleSet* s);
// Low-variance (systematic) resampling into `scratch`, then swapped in; weights become 1/n.
void resample_low_variance(SampleSet* s, SampleSet* scratch, Rng* rng);
// A pose the percepts imply (one draw, with noise), false when they imply none (localization_reset.cc).
// With `facing` (rad), a pose drawn from a corner or the circle alone is turned to its mirror image
// (-x, -y, theta + pi), which sees them the same, when it faces more than 90 degrees away from `facing`.
bool pose_from_percepts(const LocalizationParams& p, const FieldModel& f, const LocalizationPercepts& obs, Rng* rng,
                        Pose2* out, const double* facing = nullptr);
// Replaces `count` random samples by the likeliest of reset_candidates drawn poses each; returns how many.
int sensor_reset(const LocalizationParams& p, const FieldModel& f, const LineDistanceTables& t,
                 const LocalizationPercepts& obs, const PerceptEvaluator& eval, int count, SampleSet* s, Rng* rng,
                 const double* facing = nullptr);
// Weighted mean and covariance of the best cluster (localization_estimate.cc); `cell` is scratch (sized on the
// first call, kept between calls).
void estimate_pose(const LocalizationParams& p, const FieldModel& f, const SampleSet& s, std::vector<double>* cell,
                   LocalizationResult* out);

class Localizer {
 public:
  explicit Localizer(const LocalizationParams& params = LocalizationParams(), const FieldModel& field = field_2005());
  // Checks the parameters, sizes every buffer and builds the distance tables.
  LocalizationStatus init();
  bool initialised() const { return ready_; }
  const LocalizationParams& params() const { return p_; }
  const FieldModel& field() const { return f_; }
  const SampleSet& samples() const { return s_; }
  const LineDistanceTables& tables() const { return tables_; }

  // Samples around a known pose (Gaussian, mm and rad), or uniform over the carpet (starting anywhere).
  void reset_to(const Pose2& pose, double pos_sigma, double rot_sigma);
  void reset_uniform();
  // One frame: the odometry pose (the robot's own frame; only differences count) and the percepts.
  LocalizationStatus update(const Pose2& odometry, const LocalizationPercepts& obs, LocalizationResult* out);

 private:
  LocalizationParams p_;
  FieldModel f_;
  LineDistanceTables tables_;
  SampleSet s_, scratch_;
  PerceptEvaluator eval_;
  std::vector<double> cells_;
  Rng rng_;
  Pose2 last_odo_;
  bool have_odo_ = false, ready_ = false, lost_ = false;
  bool side_confirmed_ = false;  // the last frame with coloured landmarks agreed with the estimate
  double short_avg_ = 0, long_avg_ = 0;
};

}  // namespace cmdash
