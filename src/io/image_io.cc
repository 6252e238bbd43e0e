#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <mvio/core/error.h>
#include <mvio/io/image_io.h>
#include <mvio/io/output.h>

namespace mvio {

void writeGrayPng(const std::string& path, const GrayImage& image) {
  MVIO_ASSERT(image.width > 0 && image.height > 0 &&
                  image.pixels.size() == static_cast<std::size_t>(image.width) *
                                             static_cast<std::size_t>(image.height),
              "cannot write a {}x{} image with {} pixels", image.width, image.height,
              image.pixels.size());
  // OpenCV only reads through this header; const_cast because cv::Mat has no const view.
  const cv::Mat mat(image.height, image.width, CV_8UC1,
                    const_cast<std::uint8_t*>(image.pixels.data()));
  std::vector<std::uint8_t> png;
  try {
    if (!cv::imencode(".png", mat, png)) throw InputError(path, 0, "", "PNG encoding failed");
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, "", std::string("PNG encoding failed: ") + e.what());
  }
  writeFileAtomically(path, std::string(png.begin(), png.end()));
}

GrayImage readGrayImage(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(
        path, 0, "",
        std::filesystem::exists(path, ec) ? "not a regular file" : "no such image file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open for reading");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path, 0, "", "read failed");
  if (bytes.empty()) throw InputError(path, 0, "", "empty file, not an image");
  cv::Mat mat;
  try {
    mat = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, "", std::string("not a decodable image: ") + e.what());
  }
  if (mat.empty() || mat.type() != CV_8UC1) {
    throw InputError(path, 0, "", "not a decodable image");
  }
  GrayImage img(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) {
    std::memcpy(
        img.pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(mat.cols),
        mat.ptr<std::uint8_t>(y), static_cast<std::size_t>(mat.cols));
  }
  return img;
}

}  // namespace mvio
