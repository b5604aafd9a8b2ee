// Goals and beacons on a segmented frame (CMDash'05 report, section 2; docs/landmarks.md).
//
// Beacons (src/landmarks_beacons.cc):
//   1. pair each pink region with a goal-coloured region stacked on it along the image's vertical
//      (the direction in which a vertical line runs in the image at that place, from the camera's
//      pose), of similar width; the band above is the beacon's top band;
//   2. walk the beacon's axis through the class map and measure where its colours change: the top
//      of the upper band (400 mm), the border of the bands (300 mm), the lower band's end on the white
//      base (200 mm) and the base's foot on the carpet (0 mm), each where the image shows it;
//   3. range: the horizontal distance at which those heights, seen from the camera's height, take the
//      measured elevations (least squares: each cue's error is its pixel error times the range);
//      without two cues, the bands' width against the beacon's diameter;
//   4. the axis's ground point is one radius behind the surface along the bearing.
// Goals (src/landmarks_goals.cc):
//   1. the goal's colour regions (not beacon bands) that straddle the horizon (a goal is 300 mm tall,
//      above every ERS-7 camera);
//   2. per image column the goal's lowest pixel, and whether the carpet follows below it;
//   3. each post is the goal's lowest contact at either end of the goal (the front face of a side
//      wall is the goal's nearest part there: the outline rises from it towards the back wall and
//      along an outer face), with the carpet beside it (a robot in front hides it);
//   4. range from the post's base on the ground and its top at the goal's height, by the same least
//      squares.
//
// Image coordinates are pixels (u right, v down, integer = pixel centre); ground points are in the
// robot frame (mm, x forward, y left). Buffers are sized by the constructor; detect() allocates
// nothing and never throws; capacities are fixed and overflow is counted.
#pragma once
#include <cstdint>
#include <vector>

#include "cmdash/camera.h"
#include "cmdash/image.h"
#include "cmdash/segmentation.h"

namespace cmdash {

// The class indices of a class map (-1 where the map has no such class).
struct LandmarkClasses {
  int green = 1, white = 2, yellow = 4, skyblue = 5, pink = 6;
};

// A beacon band's or a goal's colour.
enum class LandmarkColor : std::uint8_t { Pink = 0, Yellow = 1, Skyblue = 2 };

struct LandmarkParams {
  // The field model (calib_data/field_2005.json), mm.
  double beacon_height_mm = 400.0;   // top of the upper band
  double beacon_border_mm = 300.0;   // border between the bands
  double beacon_base_mm = 200.0;     // top of the white base
  double beacon_radius_mm = 50.0;
  double goal_height_mm = 300.0;
  double goal_depth_mm = 300.0;      // mouth to back wall
  double goal_wall_mm = 20.0;        // a side wall's thickness (its front face is the post)
  double post_spacing_mm = 820.0;    // between a goal's two post points
  // Beacons.
  int min_band_area = 3;             // px: smaller regions are no band
  int max_band_regions = 12;         // the largest regions of each colour considered
  double band_gap_px = 2.0;          // the bands' facing ends may be this far apart (mixed pixels, of any class)
  double band_width_ratio = 2.5;     // the wider band over the narrower one, at most
  double band_size_ratio = 2.0;      // a band's width against the beacon's diameter at its range: within
                                     // [1 / ratio, ratio] (an occluded or cut band is only checked above)
  int axis_gap_px = 1;               // pixels of another class bridged along the axis (mixed borders)
  // Goals.
  int min_goal_area = 8;             // px: the goal's largest region at least this big
  double goal_region_share = 0.02;   // other regions of its colour join it from this share of its area
  int contact_search_px = 2;         // below a column's lowest goal pixel, the carpet within this many
                                     // pixels (unnamed mixed pixels between)
  double line_width_mm = 30.0;       // ... past a field line's white, at most this wide on the ground (the rules'
                                     // 25 mm, painted up to 30; the goal line runs right in front of the posts)
  double post_rise_px = 1.0;         // the outline rising this far from a post ends the search for it
  double post_rise_rel = 0.0;        // ... or this share of the post's image height (or the goal's), when larger
  double post_height_ratio = 1.5;    // a post's image height against the goal's height at its range
  double cue_agreement = 0.1;        // a post's top cue is kept when its range agrees with the base's
  double max_range_mm = 8000.0;      // landmarks farther away are dropped
  int max_beacons = 4;
  int max_goals = 2;
};

struct BeaconPercept {
  LandmarkColor top = LandmarkColor::Pink, bottom = LandmarkColor::Yellow;  // bands, top first
  double image[2] = {0, 0};   // the axis point at the band border, projected (px)
  double ground[2] = {0, 0};  // robot frame, mm: under the axis
  double distance = 0;        // hypot(ground), mm
  int cues = 0;               // heights measured along the axis (0 when the width gave the range)
  double residual_mm = 0;     // RMS of the height cues about the fit
  int top_region = -1, bottom_region = -1;  // Segmenter region indices of the bands
};

struct PostPercept {
  double image[2] = {0, 0};   // where the post meets the carpet (px)
  double ground[2] = {0, 0};  // robot frame, mm
  double distance = 0;
  bool left = true;           // the goal's left end in the image
  bool top_cue = false;       // the post's top gave a second range cue
};

struct GoalPercept {
  LandmarkColor color = LandmarkColor::Yellow;
  int bbox[4] = {0, 0, 0, 0};  // u0, v0, u1, v1 of its regions, inclusive
  int area = 0;
  int num_posts = 0;
  PostPercept posts[2];
};

enum class LandmarkStatus { Ok = 0, BadMap, NoHorizon };
const char* landmark_status_name(LandmarkStatus s);

// Range along a vertical feature: the horizontal distance (mm) from the camera at which heights
// z[i] (mm, robot frame) are seen through pixels (u[i], v[i]), by least squares on z; the bearing
// (unit robot-frame direction) of the ray through (u[0], v[0]). False when the cues cannot fix it.
bool vertical_range(const Camera& camera, const double* u, const double* v, const double* z, int n,
                    double* range, double bearing[2], double* rms_mm);

// The bearing (unit, robot frame) of the ray through pixel (u, v) and its slope (its z over its
// horizontal length). False when the ray is vertical.
bool ray_bearing(const Camera& camera, double u, double v, double bearing[2], double* slope);

// The image direction (unit, pixels) in which a vertical line in the world rises at pixel (u, v).
void image_up(const Camera& camera, double u, double v, double* du, double* dv);

// The goal and beacon detector for one image size. Not thread-safe: one per thread.
class LandmarkDetector {
 public:
  LandmarkDetector(int width, int height, const LandmarkParams& params = LandmarkParams(),
                   const LandmarkClasses& classes = LandmarkClasses());

  // Detects beacons and goals in the Segmenter's last frame (its class map, regions and per-class
  // lists) seen through `camera`. BadMap when the class map's size differs from the constructor's;
  // NoHorizon when the camera looks straight up or down.
  LandmarkStatus detect(const Segmenter& seg, const Camera& camera);

  const BeaconPercept* beacons() const { return beacons_.data(); }
  int num_beacons() const { return num_beacons_; }
  const GoalPercept* goals() const { return goals_.data(); }
  int num_goals() const { return num_goals_; }
  // Candidates that did not fit the capacities in the last frame.
  int dropped() const { return dropped_; }

  const LandmarkParams& params() const { return params_; }
  std::size_t memory_bytes() const;

 private:
  void find_beacons(const Segmenter& seg, const Camera& camera);
  bool measure_beacon(const Region& top, const Region& bottom, int top_cls, int bottom_cls, const Camera& camera,
                      BeaconPercept* out);
  void find_goal(const Segmenter& seg, const Camera& camera, int cls, LandmarkColor color);
  bool find_post(const GoalPercept& g, bool left, const Camera& camera, PostPercept* out) const;
  bool carpet_below(int u, int v, const Camera& camera) const;
  bool white_is_line(int u, int v, int e, const Camera& camera) const;
  int white_lower_edge(int u, int r0, int reach) const;
  int outline_step(const GoalPercept& g, int u, int dir) const;
  int outline_metric(std::size_t k, bool extent) const;
  bool on_goal_line(const PostPercept& p) const;
  void post_columns(const GoalPercept& g, int step, int best, bool extent, const Camera& camera, int* p0, int* p1) const;
  bool ground_colour_below(int u, int v) const;
  int cls_at(double u, double v) const;  // class at the nearest pixel, -1 outside the image
  bool used(int region) const;
  int axis_runs(int n);

  LandmarkParams params_;
  LandmarkClasses classes_;
  int width_, height_;
  const ImageView* map_ = nullptr;  // the frame being detected (only during detect())
  std::vector<int> bottom_, top_;   // per column of a goal: lowest and highest goal pixel, -1 none
  std::vector<std::uint8_t> contact_, top_ok_;  // per column: carpet below the lowest / a free top
  std::vector<std::int16_t> axis_;  // classes sampled along a beacon's axis (-1 outside the image)
  struct AxisRun {
    int cls = -1, i0 = 0, i1 = 0;   // samples i0..i1 of one class along the axis
  };
  std::vector<AxisRun> axis_runs_;
  std::vector<int> used_;           // regions taken as beacon bands this frame
  int num_used_ = 0;
  std::vector<BeaconPercept> beacons_;
  std::vector<GoalPercept> goals_;
  int num_beacons_ = 0, num_goals_ = 0, dropped_ = 0;
};

}  // namespace cmdash
