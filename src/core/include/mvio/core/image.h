#pragma once
/// An 8-bit grayscale image, row-major, without padding: the type mvio's public interfaces
/// pass images in, so that OpenCV stays private to the modules that use it (io, frontend).
#include <cstdint>
#include <vector>

#include <mvio/core/assert.h>

namespace mvio {

struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  ///< width * height, row after row

  GrayImage() = default;
  GrayImage(int w, int h, std::uint8_t fill = 0)
      : width(w),
        height(h),
        pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {
    MVIO_ASSERT(w >= 0 && h >= 0, "negative image size");
  }
  bool empty() const { return pixels.empty(); }
  std::uint8_t& at(int x, int y) {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
  std::uint8_t at(int x, int y) const {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
};

}  // namespace mvio
