// Segmentation, each step timed alone (Segmenter::process_profiled): the benchmark's split. The
// differences of prefix timings (process_until) were useless on a shared host: each prefix was a
// separate best-of-N over whole frames, so a step's share was the difference of two noisy minima
// (0.0 us for a step that must cost something). Here every step is timed in the same call by the
// thread's CPU clock (nanosecond resolution, not charged for other processes' time), and callers
// take medians over many calls.
#include <ctime>

#include "cmdash/segmentation.h"
#include "segmentation_steps.h"

namespace cmdash {
namespace {

std::int64_t thread_ns() {
#if defined(CLOCK_THREAD_CPUTIME_ID)
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
#else
  return static_cast<std::int64_t>(std::clock()) * (1000000000 / CLOCKS_PER_SEC);
#endif
}

}  // namespace

void Segmenter::connect_all_rows() {
  for (int v = 1; v < params_.height; ++v) {
    const std::size_t r = static_cast<std::size_t>(v);
    connect_rows(row_start_[r - 1], row_start_[r], row_start_[r], row_start_[r + 1]);
  }
}

SegStatus Segmenter::process_profiled(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr,
                                      SegStepTimes& times) {
  times = SegStepTimes{};
  const SegStatus s = check_inputs(yuv, table, corr);
  if (s != SegStatus::Ok) {
    clear_outputs();
    return s;
  }
  std::int64_t t[kSegSteps + 1];
  t[0] = thread_ns();
  seg_detail::classify_frame(yuv, table, corr != nullptr && corr->loaded() ? corr : nullptr, map());
  t[1] = thread_ns();
  encode_runs(false);
  t[2] = thread_ns();
  connect_all_rows();
  t[3] = thread_ns();
  clear_regions();
  extract_regions();
  t[4] = thread_ns();
  build_lists();
  t[5] = thread_ns();
  merge_by_density();
  t[6] = thread_ns();
  for (int k = 0; k < kSegSteps; ++k) times.ns[static_cast<std::size_t>(k)] = t[k + 1] - t[k];
  return SegStatus::Ok;
}

}  // namespace cmdash
