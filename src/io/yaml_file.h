#pragma once
// Private to io: loading OpenCV / Kalibr style YAML files with errors naming the file, line
// and key.
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include <mvio/core/types.h>

namespace mvio::detail {

/// Parses a YAML file; lines starting with '%' (OpenCV's "%YAML:1.0" directive, which is not
/// YAML) are dropped. InputError if the file cannot be read or is not YAML.
YAML::Node loadYamlFile(const std::string& path);

/// The line (1-based) of a node, for messages.
std::size_t lineOf(const YAML::Node& n);

/// node[key]; InputError naming the key if it is missing.
YAML::Node require(const std::string& path, const YAML::Node& map, const std::string& key);
double requireDouble(const std::string& path, const YAML::Node& map, const std::string& key);
int requireInt(const std::string& path, const YAML::Node& map, const std::string& key);
std::string requireString(const std::string& path, const YAML::Node& map, const std::string& key);
/// A flat sequence of exactly n finite numbers.
std::vector<double> requireNumbers(const std::string& path, const YAML::Node& map,
                                   const std::string& key, std::size_t n);
/// A 4x4 homogeneous transform, as an OpenCV matrix {rows, cols, data} or a sequence of 4
/// rows; the bottom row must be [0 0 0 1] and the rotation orthonormal to 1e-3 (it is then
/// projected onto SO(3)).
Mat4 requireTransform(const std::string& path, const YAML::Node& map, const std::string& key);

}  // namespace mvio::detail
