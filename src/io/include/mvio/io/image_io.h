#pragma once
/// Grayscale image files (PNG and whatever else OpenCV's imgcodecs decodes), without
/// exposing OpenCV: images cross the interface as mvio::GrayImage.
#include <string>

#include <mvio/core/image.h>

namespace mvio {

/// Writes an 8-bit grayscale PNG whole or not at all (temporary name, then rename), creating
/// the parent folder. InputError naming the file on failure.
void writeGrayPng(const std::string& path, const GrayImage& image);

/// Reads an image file as 8-bit grayscale (colour is converted, 16-bit scaled down).
/// InputError naming the file if it is missing, unreadable or not a decodable image.
GrayImage readGrayImage(const std::string& path);

}  // namespace mvio
