// Robot and ball detection on a segmented frame (CMDash'05 report, section 2.4; docs/robots.md).
//
// Dark-blue uniforms segment as black, like the background and the shadows, so robots are found
// as obstacles on the field rather than by colour:
//   1. sample the class map on a grid of step `grid_step` px whose rows are parallel to the
//      camera's horizon (so a rolled camera is handled);
//   2. find the field boundary: per grid column the highest start of a run of green; where robot
//      colours stand just above it, the column's edge is hidden by an occluder and is bridged from
//      the free columns beside it;
//   3. remove field lines: short white runs with green above and below whose ground extent is at
//      most a few line widths;
//   4. scan each column below the boundary for obstacle stretches, each ended by `field_run`
//      green-or-orange samples in a row; drop short stretches, group neighbouring columns whose
//      stretches end at a similar row, merge groups that are one robot (by their ground points
//      through the camera), form each group's box (refined at full resolution, followed up past
//      the boundary through robot colours), and drop boxes that are implausible for a robot at
//      the box's ground distance, only dark, or only white (lines, beacon bases);
//   5. team: red pixels of convincing size (an area in mm^2 at the box's range) mean red, else blue;
//   6. ground point: the bottom centre of the box projected onto the ground through the camera;
//   7. the ball: the best orange region of plausible shape and size (from the Segmenter's orange
//      list), with its image radius and ground position.
//
// Image coordinates are pixels (u right, v down, integer = pixel centre); ground points are in
// the robot frame (mm, x forward, y left). Buffers are sized by the constructor; detect()
// allocates nothing and never throws; capacities are fixed and overflow is counted.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "cmdash/camera.h"
#include "cmdash/image.h"

namespace cmdash {

struct Region;  // segmentation.h

// What a class index means to the detector. Indices not named are Unknown: unclassified pixels
// (mixed edges between classes, colour-table holes) neither start nor end an obstacle stretch.
enum class PixelRole : std::uint8_t {
  Field = 0,     // green carpet
  Ball = 1,      // orange: never an obstacle, the ball is on the field
  White = 2,     // white: a field line (removed when short and bounded by green) or a robot's body
  Red = 3,       // a red uniform
  Dark = 4,      // black and dark blue: robots' dark parts, blue uniforms, background, shadows
  Blue = 5,      // blue when a colour table separates it: counted against red for the team
  Landmark = 6,  // goal and beacon colours (yellow, sky-blue, pink): not robots
  Unknown = 7,   // unclassified and unnamed classes
  Out = 8,       // outside the image (grid samples only)
};

// The class indices of a class map (-1 where the map has no such class).
struct RobotClasses {
  int green = 1, white = 2, orange = 3, yellow = 4, skyblue = 5, pink = 6, red = 7, blue = 8, black = 9;
};

struct RobotParams {
  int grid_step = 4;                  // px between grid samples, along and across the horizon
  int field_run = 4;                  // green-or-orange samples in a row that end an obstacle stretch
  int boundary_run = 4;               // green samples in a row that start the field in a column: as
                                      // many as end an obstacle stretch (field_run), so that the
                                      // green speckle of a dark wall or hall past the carpet (a colour
                                      // table's mixed pixels there) does not start the field above
                                      // its real edge (issue 13; 2 before)
  int min_stretch = 2;                // samples: shorter obstacle stretches are dropped
  double occluder_lookup_mm = 90.0;   // how far (at the column's ground range) above a column's green
                                      // start robot colours mean an occluder's foot (its dark paw
                                      // between) rather than the field's edge
  double line_max_ground_mm = 160.0;  // a white run bounded by green is a line up to this ground extent
  double bottom_tolerance = 0.35;     // neighbouring stretches group when their ends differ by at most
                                      // this fraction of the longer one (and at least one sample)
  // A robot's plausible extent at the box's ground distance (ERS-7: about 160 mm wide head-on,
  // 300 mm long side-on, 275 mm tall standing).
  double robot_height_mm = 275.0;     // the top of a robot whose top is hidden
  double max_robot_extent_mm = 450.0; // neighbouring groups merge into one robot only up to this width
  double same_robot_mm = 320.0;       // neighbouring groups standing at ground distances this close
                                      // are one robot (legs seen at an angle)
  double part_height_mm = 290.0;      // a narrow group whose lower end floats this high (at most)
  double part_min_height_mm = 140.0;  // above a neighbour's ground point is part of that robot
  double part_width_mm = 150.0;       // (its head), when no wider than this there
  double overhang_mm = 150.0;         // a head overhangs the legs' columns by at most this
  double top_gap_mm = 110.0;          // dark gaps (visor, neck) bridged when following a robot's
                                      // colours up past the field boundary
  double min_colour_fraction = 0.08;  // a group with a smaller share of robot colours (white, red,
                                      // blue) is "dark" (a black or dark grey ERS-7, a shadow, the
                                      // background): kept only on geometric evidence that it stands
  double min_dark_height_mm = 100.0;  // a dark group stands when its top, at its foot's distance,
                                      // is at least this high (a fallen ERS-7 is about 160 mm):
                                      // a shadow lies flat, so its top is near the ground
  double dip_samples = 1.5;           // a column's green start this far (grid samples) below the
                                      // field's convex boundary is hidden by something standing
  // An ERS-7 not cut by the image's side is at least as wide as seen head-on (its legs' span, about
  // 160 mm; uncut true boxes on the development sets: 1st percentile 184 mm); three quarters of that
  // leaves room for a leg lost to segmentation. Narrower boxes are shadows' and the background's
  // slivers at the field's edge (issue 13).
  double min_width_mm = 120.0;
  double max_width_mm = 600.0;
  double min_height_mm = 60.0;
  double max_height_mm = 600.0;
  double min_red_area_mm2 = 1200.0;   // red of convincing size: this area at the box's range, in px
  int min_red_pixels = 3;
  double max_contained = 0.7;         // a box with this share of its area inside a larger box is
                                      // a piece of that robot, and is dropped
  int edge_pixels = 2;                // full-resolution trimming: an edge row/column holds a robot
                                      // when at least this many of its pixels do
  int max_robots = 10;                // capacity of the output
};

struct RobotPercept {
  int bbox[4] = {0, 0, 0, 0};  // u0, v0, u1, v1, inclusive pixel bounds
  int team = 1;                // 0 red, 1 blue
  double ground[2] = {0, 0};   // robot frame, mm: the ground point under the bottom centre
  double distance = 0;         // hypot(ground), mm
  int red_pixels = 0, blue_pixels = 0;
  int columns = 0;             // grid columns in its group
  bool top_estimated = false;  // the top was above the field boundary: set from robot_height_mm
  bool cut = false;            // the box touches the image border
};

enum class RobotStatus { Ok = 0, BadMap, NoGround };

// The robot detector for one image size. Not thread-safe: one per thread.
class RobotDetector {
 public:
  RobotDetector(int width, int height, const RobotParams& params = RobotParams(),
                const RobotClasses& classes = RobotClasses());

  // Detects robots in a class map (channels = 1, same size as the constructor's). Returns Ok with
  // zero or more robots, BadMap on a map of the wrong size, NoGround when the camera sees no
  // ground (its horizon is below the image or undefined looking up).
  RobotStatus detect(const ImageView& class_map, const Camera& camera);

  const RobotPercept* robots() const { return robots_.data(); }
  int num_robots() const { return num_robots_; }
  // Groups or stretches that did not fit the capacities in the last frame.
  int dropped() const { return dropped_; }

  // The reduced (grid) image of the last frame, for drawing and tests: the role (a PixelRole,
  // after line removal) of sample (column i, row j), grid_cols() x grid_rows(); and the field
  // boundary per column (grid rows, may be fractional; grid_rows() where a column has no field).
  int grid_cols() const { return ncols_; }
  int grid_rows() const { return nrows_; }
  std::uint8_t grid_role(int i, int j) const {
    return grid_[static_cast<std::size_t>(j) * static_cast<std::size_t>(max_cols_) + static_cast<std::size_t>(i)];
  }
  const float* boundary() const { return top_.data(); }
  // The image point of grid sample (i, j).
  void grid_point(double i, double j, double* u, double* v) const;

  const RobotParams& params() const { return params_; }
  const std::array<std::uint8_t, 256>& roles() const { return role_; }
  std::size_t memory_bytes() const;

  // The last frame's column groups (merged ones point at their root through `parent`), for
  // drawing and tests. Rows and columns are grid indices.
  struct Group {
    int i0, i1;
    int top, bottom;  // grid rows: min top, max bottom over its columns
    int touches, cuts, landmarks, count, samples, colour, other;  // other: red, blue, dark samples
    int uniform;      // red and blue samples
    int top_out;      // columns whose stretch reaches the image's top edge
    int parent;       // merging: union-find over groups
    int foot_state;   // the ground under its lower end: -1 not yet computed, 0 none, 1 below
    double foot_range, foot_dist;  // mm: from the camera, and along the ground
  };
  int num_groups() const { return ngroups_; }
  const Group& group(int k) const { return groups_[static_cast<std::size_t>(k)]; }

 private:
  struct Stretch {
    std::int16_t top, bottom;  // grid rows, inclusive
    std::int16_t group;
    std::uint8_t touches_top, cut, landmark_above, colour, other, uniform;  // robot colours; red, blue, dark; red, blue
    std::uint8_t top_out;  // the sample above its top is outside the image
  };

  void sample_grid(const ImageView& map);
  void remove_lines(const Camera& camera);
  void find_boundary(const Camera& camera);
  void mark_dips();
  bool stands(const Group& g, const Camera& camera) const;
  bool past_border(const Group& g) const;
  static constexpr std::uint8_t kDip = 2;  // occluded_ bit: the green start dips under the convex edge
  bool hull_ok_ = false;                   // the last frame's convex edge was found
  bool bridged(const Group& a, const Group& b) const;
  void scan_columns();
  void merge_groups(const Camera& camera);
  int root(int g);
  void form_box(int g, const ImageView& map, const Camera& camera);
  struct TopScan {
    int top = 0;          // grid row of the highest robot colour above the boundary
    bool out = false;     // the colours reach the image's top edge
    bool colour = false;  // any robot colour above the boundary
    int evidence = 0;     // uniform samples, or dark parts bridged between robot colours
    int landmark = 0;     // columns whose colours end at a landmark's colour
    int uniform = 0;      // red and blue samples above the boundary
  };
  TopScan scan_top(const Group& g, double range_mm, const Camera& camera) const;
  void join(int ra, int rb);
  void select_robots();
  bool adjacent(const Group& a, const Group& b) const;
  void boundary_rows();
  bool below_boundary(int u, int v) const { return v >= below_row_[static_cast<std::size_t>(u)]; }
  bool ground_range(double i, double j, const Camera& camera, double* range, double* dist) const;

  RobotParams params_;
  RobotClasses classes_;
  int width_, height_;
  int max_cols_, max_rows_;
  std::array<std::uint8_t, 256> role_{};
  // The grid frame: sample (i, j) sits at centre + s_i * d + t_j * n, d along the horizon, n
  // towards the ground, s_i = s0 + i * step, t_j = t0 + j * step.
  double cu_ = 0, cv_ = 0, du_ = 1, dv_ = 0, nu_ = 0, nv_ = 1, s0_ = 0, t0_ = 0;
  int ncols_ = 0, nrows_ = 0;
  const ImageView* map_ = nullptr;     // the frame being detected (only during detect())
  std::vector<std::uint8_t> grid_;     // roles
  std::vector<float> top_;             // field boundary per column
  std::vector<int> green_start_;       // per column, first green run start (or nrows)
  std::vector<std::uint8_t> occluded_; // per column: the green start is an occluder's foot
  std::vector<int> hull_;              // scratch: columns on the field's convex boundary
  static constexpr int kMaxStretches = 4;
  std::vector<Stretch> stretches_;     // kMaxStretches per column
  std::vector<std::uint8_t> nstretch_;
  std::vector<Group> groups_;
  std::vector<int> below_row_;         // per image column: the first row below the field boundary
  std::vector<float> row_tmp_;         // scratch for below_row_
  int ngroups_ = 0;
  std::vector<RobotPercept> candidates_;  // boxes before the containment test
  std::vector<std::uint8_t> keep_;
  int num_candidates_ = 0;
  std::vector<RobotPercept> robots_;
  int num_robots_ = 0;
  int dropped_ = 0;
};

// The team of a robot whose box is `bbox` (u0, v0, u1, v1 inclusive) at `range_mm` from the
// camera: red when the red pixels inside reach the convincing area and outnumber the blue ones.
// Returns 0 red, 1 blue; counts are written when the pointers are given.
int robot_team(const ImageView& class_map, const int bbox[4], double range_mm, double fx, double fy,
               const RobotParams& params, const RobotClasses& classes, int* red_pixels = nullptr,
               int* blue_pixels = nullptr);

// The ground point (robot frame, mm) under the bottom centre of `bbox`, and its distance from
// the robot-frame origin. False when that pixel does not see the ground.
bool box_ground_point(const Camera& camera, const int bbox[4], double ground[2], double* distance);

struct BallParams {
  double diameter_mm = 85.0;
  int min_area = 3;                 // px
  int max_candidates = 8;           // the largest orange regions considered
  double min_fill = 0.45;           // region area over the area of its estimated circle
  double min_aspect = 0.55;         // bounding-box short side over long side, for an uncut region
  double min_size_ratio = 0.4;      // image radius over the radius a ball would have at the ground
  double max_size_ratio = 2.5;      // distance its bottom sees (loose: the pose may be off)
};

struct BallPercept {
  bool found = false;
  double u = 0, v = 0;         // image centre, px
  double radius_px = 0;
  double ground[2] = {0, 0};   // robot frame, mm: under the ball's centre
  double distance = 0;         // hypot(ground), mm
  int area = 0;                // orange pixels of its region
  double score = 0;            // shape quality in [0, 1]
  bool cut = false;            // the region touches the image border
};

// The ball among the orange regions of one frame: the per-class list that starts at `head` in
// `regions` (Segmenter::class_head(orange), Segmenter::regions()), largest first. The best
// region of plausible shape and size wins; `out->found` is false when none is plausible.
void detect_ball(const Region* regions, int head, int width, int height, const Camera& camera,
                 const BallParams& params, BallPercept* out);

}  // namespace cmdash
