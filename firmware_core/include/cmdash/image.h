// Image views: the core never owns frame memory it did not allocate at init.
#pragma once
#include <cstddef>
#include <cstdint>

namespace cmdash {

// An interleaved 8-bit image, `channels` bytes per pixel, rows `stride` bytes apart.
// Frames are Y, U, V (channels = 3); class maps are one byte per pixel (channels = 1).
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int channels = 3;
  std::ptrdiff_t stride = 0;  // bytes between rows

  const std::uint8_t* row(int v) const { return data + v * stride; }
};

struct MutableImageView {
  std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int channels = 3;
  std::ptrdiff_t stride = 0;

  std::uint8_t* row(int v) const { return data + v * stride; }
  ImageView view() const { return ImageView{data, width, height, channels, stride}; }
};

inline ImageView make_view(const std::uint8_t* data, int width, int height, int channels) {
  return ImageView{data, width, height, channels, static_cast<std::ptrdiff_t>(width) * channels};
}
inline MutableImageView make_mutable_view(std::uint8_t* data, int width, int height, int channels) {
  return MutableImageView{data, width, height, channels, static_cast<std::ptrdiff_t>(width) * channels};
}

}  // namespace cmdash
