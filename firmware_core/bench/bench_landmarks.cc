// Landmark stage throughput: goals and beacons on ray-cast class maps from a few ERS-7 poses
// (tests/landmark_scene.h), the regions built once per frame beforehand as the pipeline's
// segmenter would.
#include <cstdint>
#include <vector>

#include "bench.h"
#include "cmdash/landmarks.h"
#include "cmdash/segmentation.h"
#include "ers7_camera.h"
#include "landmark_scene.h"

namespace {

using namespace cmdash_testing::landmark_classes;
constexpr int kW = cmdash_testing::kLandmarkW, kH = cmdash_testing::kLandmarkH;

struct Views {
  std::vector<cmdash::Segmenter> segs;
  std::vector<std::vector<std::uint8_t>> maps;
  std::vector<cmdash::Camera> cams;
  cmdash::LandmarkDetector det{kW, kH};
  Views() {
    cmdash::SegmenterParams sp;
    sp.width = kW;
    sp.height = kH;
    const double views[][4] = {{220, 0.05, 0.0, 0.0}, {180, 0.0, 0.3, 0.02}, {250, 0.1, -0.3, -0.03}, {150, -0.05, 0.1, 0.0}};
    for (const auto& w : views) {
      cmdash_testing::Scene s;
      s.goals.push_back(cmdash_testing::Goal{2200, -300, YELLOW});
      s.beacons.push_back(cmdash_testing::Beacon{1500, 600, PINK, YELLOW});
      s.beacons.push_back(cmdash_testing::Beacon{1300, -900, SKY, PINK});
      s.boxes.push_back(cmdash_testing::Occluder{900, -100, 180, 120, 270});
      cams.push_back(cmdash_testing::ers7_camera(w[0], w[1], w[2], w[3]));
      maps.push_back(cmdash_testing::draw(cams.back(), s));
    }
    for (std::size_t k = 0; k < maps.size(); ++k) {
      segs.emplace_back(sp);
      segs.back().process_class_map(cmdash::make_view(maps[k].data(), kW, kH, 1));
    }
  }
};

const cmdash_bench::Register reg("landmarks 208x160 (goal, 2 beacons, a robot; 4 views)", 4, [] {
  static Views v;
  unsigned sum = 0;
  for (std::size_t k = 0; k < v.segs.size(); ++k) {
    v.det.detect(v.segs[k], v.cams[k]);
    sum += static_cast<unsigned>(v.det.num_beacons() + 3 * v.det.num_goals());
  }
  return sum;
});

}  // namespace
