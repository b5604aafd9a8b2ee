// Line vision (CMDash'05 report, section 2.1): field lines, their corners and the centre circle, from a
// class map (one byte per pixel, a class index) and the camera pose of the frame.
//
//   class map --(white below the horizon)--> crack contours --(split at high curvature)--> pieces
//   pieces --(straight, antiparallel, one line width apart, green on both outer sides)--> lines
//   lines --(meet at right angles on the ground)--> L and T corners
//   arcs --(centre hypotheses, the known ring fitted and checked through the camera, the halfway line,
//           the two halves' triangles)--> centre circle, X corners
//   lines --(a ring of the circle's size touching them is white: pieces of an unfound circle)--> dropped
//   lines --(cut where robot legs or the ball hide their middle)--> the pieces seen
// The steps and their parameters are described in docs/vision.md.
//
// Every output is in image coordinates (pixels, u right, v down, integer = pixel centre) and, through the
// camera pose, on the ground in the robot frame (mm, x forward, y left). Thresholds are physical (the line
// width in mm, projected through the camera at each place) or pixel quantisation, never tuned to one
// renderer. All buffers are sized in init(); detect() allocates nothing and reports overflow in the stats.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cmdash/camera.h"
#include "cmdash/image.h"

namespace cmdash {

struct LineParams {
  // The field (mm).
  double line_width_mm = 25.0;
  double circle_radius_mm = 180.0;  // to the line's centre
  // The frame's paint width (lines are painted by hand, 20-30 mm wide), measured on its wide lines: the
  // border pairs at least paint_min_px wide where projected (their measured width / the nominal
  // width's projection, the median over at least paint_min_lines of them, times line_width_mm, clamped
  // to [paint_min_mm, paint_max_mm]); line_width_mm without such lines. The visibility limit
  // (thin_min_width_px) and the thin lines' expected brightness use it: a 30 mm line is seen farther
  // than a 20 mm one.
  double paint_min_mm = 20.0;
  double paint_max_mm = 30.0;
  double paint_min_px = 4.0;
  int paint_min_lines = 2;           // 0: always line_width_mm
  // Contours.
  double horizon_margin_px = 1.0;   // pixels this close to the horizon are not ground
  int min_contour_edges = 10;        // shorter white boundaries are noise
  // Splitting and classifying (pixels: the crack contour's quantisation is +-0.5 px).
  double split_tolerance_px = 1.0;   // polygon approximation tolerance
  double merge_rms_px = 0.5;         // adjacent pieces merge when one line fits both this well...
  double merge_angle_deg = 6.0;      // ...and their directions differ by less than this
  double min_piece_px = 3.0;         // shorter straight pieces are not line borders
  // Pairing the two borders of a line.
  double pair_angle_deg = 12.0;      // borders' directions may differ by this much (perspective, noise)
  double width_tolerance_px = 1.6;   // measured width may differ from the projected width by
  double width_tolerance_rel = 0.45; //   max(px, rel * projected width)
  double min_overlap_px = 2.0;
  double min_green_fraction = 0.6;   // of the samples beyond each outer border
  double min_interior_white = 0.85;  // of the samples between the two borders
  double green_search_px = 3.0;      // how far beyond a border to look for green
  int green_run_px = 3;              // green pixels in a row that make carpet
  double min_line_px = 12.0;         // shorter lines are too short to tell from speckle
  double thin_line_length_factor = 1.0;  // ...and lines under a pixel wide shorter than this times that
  double min_collinear_px = 8.0;     // a shorter line continuing a longer one (collinear, across an occluder)
                                     //   is kept down to this; 0: never
  int short_corner_lines = 1;        // ...and so is one making a field corner with a longer one; 0: never
  int short_occluded_lines = 1;      // ...and one that ends at something standing on it (robot, ball); 0: never
  int edge_lines = 1;                // a line cut lengthwise by the image edge, from its one border; 0: off
  // Merging collinear line candidates (pieces broken by crossings or noise).
  double line_merge_offset_px = 1.0;    // ends within max(this, half a line width) of the joint line
  double line_merge_gap_widths = 3.0;   // a gap of up to this many line widths (+ 4 px) is bridged...
  double line_merge_gap_mm = 300.0;     // ...and up to this on the ground when only green or unknown is in it
  double occluded_fraction = 0.6;       // a line with this much of its length inside a robot's box is the robot's
  double hidden_split_px = 2.0;         // a line is cut where this much of its middle in a row is hidden by
                                        //   something standing on it (robot legs, the ball); 0: never cut
  double min_visible_px = 4.0;          // pieces of a cut line shorter than this are dropped
  double past_robot_ridge = 0.25;       // a line's piece between a robot's legs: its middle this many contrasts
                                        //   brighter than both sides (the legs' white, carpet); 0: not searched
  double ring_check_min_white = 0.6;    // a line is a piece of an unfound centre circle when this much of the
  int ring_check_min_samples = 8;       //   ring touching it (at least this many samples in view) is white; 0: off
  int ring_bend_check = 1;              // a line whose middle bends on the ground as the ring does is a piece of it; 0: off
  // Corners.
  double corner_ground_angle_tol_deg = 25.0;  // field corners are right angles on the ground
  double corner_end_px = 3.0;                 // intersection within max(this, line width + 1) of an end = "end"
  // Centre circle.
  double circle_radius_tol = 0.3;    // relative, on the ground
  double circle_max_center_disagreement_mm = 60.0;
  double circle_min_green_fraction = 0.75;  // inside each half
  double circle_min_ring_px = 1.0;    // ring samples thinner than this in the image are not judged
  double circle_min_white = 0.65;     // of the judged ring samples
  double max_range_mm = 4500.0;      // ground points farther than this are not used for arcs or the circle
  // Thin lines (1-2 px wide or less in the image), from the frame's Y channel when it is given: a bright
  // ridge with green on both sides whose integrated brightness excess across it is the white-green
  // contrast times the projected line width.
  int thin_lines = 1;                 // 0: off
  double thin_max_width_px = 2.0;     // wider lines are left to the border pairs
  int thin_background_px = 2;         // carpet sampled this far either side of a ridge (2..4)
  double thin_min_width_px = 0.5;     // narrower (projected) is not reliably seen: clipped there
  double thin_min_peak = 0.12;        // per sample: peak over the brighter background, in contrasts
  double thin_min_excess = 0.25;      // per sample: integrated excess, in contrast x px
  double thin_noise_k = 2.0;          // per sample: peak at least this many noise sigmas (of a difference)
  double thin_excess_lo = 0.45;       // a chain's mean excess / (contrast x projected width) within
  double thin_excess_hi = 2.2;        //   [lo, hi]
  double thin_max_rms_px = 0.45;      // a chain's straightness
  int thin_min_samples = 8;           // ridge samples in a chain
  int thin_max_gap = 2;               // scanlines a chain may skip (0..3)
  int thin_ring_partner = 1;          // a short thin-only line is a ring piece only if the ring's other half is seen
  int ring_partner_flanks = 1;        // ...and, where that half's flanks are in view, white on both of them; 0: off
  double thin_min_ground_factor = 1.0;  // a line of thin runs alone this much shorter on the ground than the
                                        //   circle's outer diameter may be a flattened piece of the ring
  // Capacities (overflow is reported in LineStats, never a crash).
  int max_points = 0;      // crack edges kept per frame; 0 = width * height
  int max_contours = 1024;
  int max_pieces = 2048;
  int max_pairs = 512;
  int max_lines = 64;
  int max_corners = 32;
  int max_arcs = 64;
};

// A field line's centre segment.
struct LinePercept {
  float image[2][2] = {{0, 0}, {0, 0}};  // (u, v) of both ends, px
  float robot[2][2] = {{0, 0}, {0, 0}};  // (x, y) of both ends on the ground, robot frame, mm
  bool has_robot = false;                // both ends project onto the ground
  float width_px = 0;                    // measured distance between the two borders
  float expected_width_px = 0;           // the line width projected at the segment's middle
  float green[2] = {0, 0};               // green fraction beyond each border
  int pieces = 0;                        // border pairs merged into this line
};

struct CornerPercept {
  char type = 'L';        // 'L', 'T' or 'X'
  float image[2] = {0, 0};
  float robot[2] = {0, 0};
  bool has_robot = false;
  float heading = 0;      // robot frame, rad: L along the bisector of its arms, T along the stem away from
                          // the bar, X along the halfway line (modulo pi)
  int line_a = -1, line_b = -1;  // the lines that make it (L: both arms; T: bar, stem), -1 for X
};

struct CirclePercept {
  bool found = false;
  float image[2] = {0, 0};   // the centre spot's pixel
  float robot[2] = {0, 0};   // mm
  float heading = 0;         // direction of the halfway line, robot frame, in [0, pi)
  float radius_mm = 0;       // as measured from the two half-discs
};

struct LineStats {
  int contours = 0, points = 0, pieces = 0, straight = 0, curved = 0, pairs = 0, arcs = 0, triangles = 0;
  int circle_hypotheses = 0;
  int circle_stage = 0;  // furthest check passed: 1 hypotheses, 2 ring, 3 halfway line, 4 halves, 5 found
  float circle_best[4] = {0, 0, 0, 0};  // best refined hypothesis: ring samples seen, white, green in, out
  int line_candidates = 0;
  int thin_ridges = 0, thin_chains = 0, thin_candidates = 0;
  // Straight runs of ridge samples a thin candidate was not made of, by the first check that failed:
  // 0 gappy (under 70% of its scanlines), 1 not straight, 2 steeper than 45 degrees to its scan,
  // 3 under the visibility limit, 4 too short, 5 too wide, 6 too faint, 7 too bright.
  int thin_rejected[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  float thin_contrast = 0;  // white - green mean Y of the frame (0: thin lines not searched)
  float thin_noise = 0;     // the carpet's Y noise, sigma
  float paint_mm = 0;       // the frame's paint width used (mm; LineParams::paint_*)
  int paint_lines = 0;      // the wide lines it was measured on (0: line_width_mm)
  bool overflow_points = false, overflow_contours = false, overflow_pieces = false, overflow_pairs = false,
       overflow_lines = false, overflow_corners = false, overflow_arcs = false;
  bool overflow() const {
    return overflow_points || overflow_contours || overflow_pieces || overflow_pairs || overflow_lines ||
           overflow_corners || overflow_arcs;
  }
};

enum class LineStatus { Ok = 0, NotInitialised, BadImage, BadClass };

// The class indices the stage reads (-1: the class map has no such class). `unknown` is the class of
// pixels the segmentation could not name (mixed pixels at a thin line's edge): a gap of unknown or green
// between two collinear pieces of a line may be bridged, a gap of anything else (a robot) may not.
struct LineClasses {
  int green = -1;
  int white = -1;
  int unknown = -1;
};
const char* line_status_name(LineStatus s);

// An inclusive pixel box of something standing on the field (a robot from the robot stage).
struct ImageBox {
  int u0, v0, u1, v1;
};

// A border segment found by some other means (the LSD baseline): image px, oriented so that white is on
// its right-hand side (rotate the direction +90 degrees in image coordinates, v down).
struct BorderSegment {
  float u1, v1, u2, v2;
};

// The frame's paint width (mm) from n wide lines' measured widths (px, between their borders) and the
// nominal width's projections there (px): line_width_mm x the median of measured / expected over the
// lines whose expected width is at least paint_min_px, clamped to [paint_min_mm, paint_max_mm];
// line_width_mm when fewer than paint_min_lines qualify (or paint_min_lines is 0). `scratch` holds n
// floats; nothing is allocated. *used (may be null): the lines it was measured on.
double frame_paint_width_mm(const LineParams& p, const float* measured_px, const float* expected_px, int n,
                            float* scratch, int* used);

// The image width (px, measured across the line's image direction (tu, tv)) of a ground line of physical
// width `width_mm` through pixel (u, v). False when (u, v) does not see the ground.
bool projected_line_width(const Camera& cam, double u, double v, double tu, double tv, double width_mm,
                          double* width_px);

class LineDetector {
 public:
  explicit LineDetector(const LineParams& params = LineParams());
  // Sizes every buffer for frames of width x height. False on a non-positive size.
  bool init(int width, int height);
  bool initialised() const { return width_ > 0; }
  const LineParams& params() const { return p_; }

  // Runs the whole stage on a class map (channels = 1) of the init size. Results stay valid until the next
  // call.
  // `occluders` (may be null): boxes of robots found by the robot stage; a line lying mostly inside one
  // is part of that robot (its white legs and body), not a field line.
  // `luma` (may be null): the (colour-corrected) frame, of which channel 0 (Y) is read, for lines too
  // thin for the class map to show.
  LineStatus detect(const ImageView& classmap, const LineClasses& classes, const Camera& cam,
                    const ImageBox* occluders = nullptr, int n_occluders = 0, const ImageView* luma = nullptr);

  // The same green-side checks, pairing, merging and corners, on border segments found elsewhere (the
  // baseline); no contours and no circle.
  LineStatus detect_from_borders(const ImageView& classmap, const LineClasses& classes, const Camera& cam,
                                 const BorderSegment* borders, int n, const ImageBox* occluders = nullptr,
                                 int n_occluders = 0);

  int width() const { return width_; }
  int height() const { return height_; }
  int num_lines() const { return n_lines_; }
  const LinePercept* lines() const { return lines_.data(); }
  int num_corners() const { return n_corners_; }
  const CornerPercept* corners() const { return corners_.data(); }
  const CirclePercept& circle() const { return circle_; }
  const LineStats& stats() const { return stats_; }

  // For drawing and tests: the straight and curved pieces of the last detect() as
  // (u1, v1, u2, v2, kind) with kind 0 straight, 1 curved (arc), 2 along the image edge or horizon.
  int num_pieces() const { return n_pieces_; }
  void piece(int i, float out[5]) const;
  // For drawing and tests: per pixel (row-major, width x height), 1 where the last detect() found a
  // thin-line ridge sample (step 6; all 0 without a frame).
  const std::uint8_t* ridge_map() const { return ridge_.data(); }

  // Internal records (public so the implementation's helpers can name them; not part of the API).
  struct Point {
    std::int16_t x2, y2;  // twice the crack midpoint (half-integer pixel coordinates)
    std::uint8_t dir, out;
  };
  struct Contour {
    int begin, n;
  };
  struct Piece {
    int contour, i0, i1;     // point range, unwrapped (i1 may exceed the contour's length)
    double cx, cy, tx, ty;   // centroid; unit direction (white on the right)
    double nx, ny, c;        // outward unit normal (non-white side), n . p = c
    double s0, s1, rms;      // extent along t relative to the centroid; fit residual
    float green, voidf;
    std::uint8_t kind;       // 0 straight, 1 curved, 2 edge, 3 rejected (too short / too rough)
  };
  struct Pair {
    int a, b;
    double score, lo, hi;  // overlap interval along a's direction
  };
  struct Cand {
    double nx, ny, c;      // centre line n . p = c
    double tx, ty;         // direction
    double s0, s1;         // extent along t (from the origin)
    double width, wexp, weight;
    double sn, sx, sy, sxx, sxy, syy;  // moments of the segment as a uniform mass (for joint fits)
    float green[2];
    int pieces, thin;      // border pairs and thin-line runs merged into it
    bool alive;
    std::uint8_t keep;     // reported: 0 no, 1 long enough alone, 2 short or 4 ring-like (kept as 3 when
                           //   continuing a 1)
    int parent;            // for a 3: the candidate it continues
  };
  struct Chain {             // ridge samples linked across scanlines
    int n, head, tail;       // samples, first and last (a list through tnext_)
    int first_a, last_a;     // scanline of its first and last sample
    float first_c, last_c;   // sub-pixel position along the scan there
    std::uint8_t scan;       // 0 columns (v varies along the scan), 1 rows
  };
  struct Arc {
    int contour, i0, i1;
    double gx, gy, r, rms;   // ground circle fit (robot frame, mm)
    bool inner;              // green (not white) towards the fitted centre: a half-disc's boundary
    double e1[2], e2[2], apex[2];  // ground points of its ends and its farthest point from their chord
    bool closed_ends;        // both ends meet straight pieces at a sharp ground corner
  };

 private:
  LineParams p_;
  int width_ = 0, height_ = 0, stride_ = 0;  // code buffer is (width + 2) x (height + 2)
  const ImageBox* occ_ = nullptr;  // this detect()'s robot boxes (the caller's; used during detect() only)
  int n_occ_ = 0;
  std::vector<std::uint8_t> code_;     // 0 void, 1 white, 2 green, 3 other
  std::vector<std::uint8_t> visited_;  // top crack of a white pixel already traced
  std::vector<std::uint8_t> vmark_;    // polygon vertices, per point
  std::vector<int> stack_;
  std::vector<Point> points_;
  std::vector<Contour> contours_;
  std::vector<Piece> pieces_;
  std::vector<Pair> pairs_;
  std::vector<Cand> cands_;
  std::vector<Arc> arcs_;
  std::vector<Chain> chains_;
  std::vector<std::uint8_t> tplane_;  // Y (ground pixels only)
  std::vector<std::int16_t> colpk_;   // per column: the rows of its Y peaks
  std::vector<int> col_n_;
  std::vector<std::uint8_t> tflag_;   // one scanline's peak flags
  std::vector<int> slot_;             // 3 scanlines x position: the chain with a sample there, -1
  std::vector<std::uint8_t> ridge_;   // per pixel: a thin-line ridge sample
  std::vector<float> tsamp_;          // ridge samples: x, y (sub-pixel centre) and integrated excess
  std::vector<int> tnext_;            // next sample of the same chain, -1 at its end
  std::vector<float> tpts_;           // one chain's samples in order
  const ImageView* luma_ = nullptr;
  double paint_mm_ = 25.0;            // this frame's paint width (frame_paint_width_mm)
  std::vector<float> pw_;             // per candidate: measured, expected width, scratch (paint width)
  ImageView cm_;
  LineClasses cls_;
  std::vector<LinePercept> lines_;
  std::vector<int> lid_;              // per line: the candidate it came from
  std::vector<int> lparent_;          // per line: the candidate it was kept for (a short piece), -1
  std::vector<CornerPercept> corners_;
  std::vector<std::int16_t> row_lo_, row_hi_;
  std::vector<double> pgeo_;          // per piece: ground (x, y) of both ends
  std::vector<std::uint8_t> pvalid_;  // per piece: both ends on the ground within range
  std::vector<float> pnorm_;          // per piece: ground direction of its outward normal
  std::vector<std::uint8_t> pnorm_ok_;
  std::vector<float> pbox_;           // per piece: ground centre and radius of its points
  std::vector<float> gpt_;            // per contour point: ground (x, y), NaN off the ground
  std::vector<float> gsc_;            // per contour point: depth direction, squared depth / lateral scales
  CirclePercept circle_;
  LineStats stats_;
  int n_points_ = 0, n_contours_ = 0, n_pieces_ = 0, n_pairs_ = 0, n_cands_ = 0, n_arcs_ = 0;
  int n_lines_ = 0, n_corners_ = 0;

  LineStatus prepare(const ImageView& classmap, const LineClasses& classes, const Camera& cam);
  bool gap_bridgeable(double ax, double ay, double bx, double by) const;
  void trace_contours();
  void split_contour(int ci, const Camera& cam);
  void measure_sides(Piece& pc) const;
  void find_arcs(int ci, int first_piece, const Camera& cam);
  void pair_pieces(const Camera& cam);
  void thin_candidates(const Camera& cam, const ImageBox* occluders, int n_occluders);
  void edge_candidates(const Camera& cam);
  Cand* new_cand(double nx, double ny, double c, double s0, double s1);
  bool ring_partner(const Camera& cam, double gx, double gy, const Cand& X) const;
  bool thin_segment(const Camera& cam, double C, const float* q, int n, int scan);
  // The centre line n . p = c (direction (-ny, nx)) at s along it: projected at least thin_min_width_px
  // wide there (its width in *w); and, by bisection from lo (wide enough) towards hi (not), where it
  // stops being so.
  bool seen_wide(const Camera& cam, double nx, double ny, double c, double s, double* w) const;
  double wide_to(const Camera& cam, double nx, double ny, double c, double lo, double hi, int iterations) const;
  bool ridge_near(double u, double v) const;
  void build_lines(const Camera& cam, const ImageBox* occluders, int n_occluders);
  void find_corners(const Camera& cam);
  void find_circle(const Camera& cam);
  bool refine_circle(const Camera& cam, double* cx, double* cy) const;
  int circle_evidence(const Camera& cam, double cx, double cy, double heading, bool split, int counts[2][6],
                      int* in_view) const;
  void add_x_corners(const Camera& cam);
  void split_hidden(const Camera& cam, const ImageBox* occluders, int n_occluders);
  void continue_past_robots(const Camera& cam, const ImageBox* occluders, int n_occluders);
  double luma_at(double u, double v) const;
  bool ring_piece(const Camera& cam, const LinePercept& L) const;
  bool curved_on_ground(const Camera& cam, const LinePercept& L) const;
  bool on_other_line(const LinePercept& self, double u, double v) const;
  void drop_ring_pieces(const Camera& cam);
  void drop_orphans();  // short lines kept for a line that was since dropped
  bool in_box(double u, double v) const;  // inside (or on) one of this detect()'s robot boxes
  std::uint8_t code_at(double u, double v) const {
    const int x = static_cast<int>(u + 1.5) - 1, y = static_cast<int>(v + 1.5) - 1;  // round half up, >= -1
    if (u < -1.5 || v < -1.5 || x > width_ || y > height_) return 0;
    return code_[static_cast<std::size_t>(y + 1) * stride_ + (x + 1)];
  }
  // Point i of a contour, i unwrapped in 0..2n.
  const Point& pt(const Contour& c, int i) const {
    return points_[c.begin + (i < c.n ? i : i < 2 * c.n ? i - c.n : i - 2 * c.n)];
  }
};

}  // namespace cmdash
