#include "yaml_file.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <Eigen/LU>

#include <mvio/core/error.h>

namespace mvio::detail {

YAML::Node loadYamlFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  std::stringstream text;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '%') line.clear();
    text << line << '\n';
  }
  try {
    YAML::Node root = YAML::Load(text.str());
    if (!root.IsMap()) throw InputError(path, 0, "", "expected a YAML map");
    return root;
  } catch (const YAML::Exception& e) {
    throw InputError(path, static_cast<std::size_t>(e.mark.line + 1), "",
                     fmt::format("not valid YAML: {}", e.msg));
  }
}

std::size_t lineOf(const YAML::Node& n) {
  return n.Mark().line >= 0 ? static_cast<std::size_t>(n.Mark().line + 1) : 0;
}

YAML::Node require(const std::string& path, const YAML::Node& map, const std::string& key) {
  if (!map.IsMap()) throw InputError(path, lineOf(map), key, "expected a map holding this key");
  YAML::Node n = map[key];
  if (!n) {
    // A missing key has no line; name the map it should be in when that is not the root.
    const std::size_t at = lineOf(map);
    throw InputError(path, 0, key,
                     at > 1 ? fmt::format("missing key (in the map starting at line {})", at)
                            : std::string("missing key"));
  }
  return n;
}

double requireDouble(const std::string& path, const YAML::Node& map, const std::string& key) {
  const YAML::Node n = require(path, map, key);
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    throw InputError(path, lineOf(n), key, "not a number");
  }
  if (!std::isfinite(v)) throw InputError(path, lineOf(n), key, "not a finite number");
  return v;
}

int requireInt(const std::string& path, const YAML::Node& map, const std::string& key) {
  const YAML::Node n = require(path, map, key);
  try {
    return n.as<int>();
  } catch (const YAML::Exception&) {
    throw InputError(path, lineOf(n), key, "not an integer");
  }
}

std::string requireString(const std::string& path, const YAML::Node& map, const std::string& key) {
  const YAML::Node n = require(path, map, key);
  if (!n.IsScalar()) throw InputError(path, lineOf(n), key, "expected a string");
  return n.as<std::string>();
}

namespace {
/// The numbers of a flat sequence, or of a sequence of rows (a matrix), in order. Deeper
/// nesting is refused: no file has it, and an alias can make a sequence hold itself
/// (`&a [*a]`), which would recurse without end.
std::vector<double> numbers(const std::string& path, const YAML::Node& seq, const std::string& key,
                            bool in_row = false) {
  if (!seq.IsSequence()) throw InputError(path, lineOf(seq), key, "expected a sequence of numbers");
  std::vector<double> out;
  for (const auto& e : seq) {
    if (e.IsSequence()) {
      if (in_row) {
        throw InputError(path, lineOf(e), key,
                         "expected numbers or rows of numbers, found a sequence nested deeper");
      }
      const auto inner = numbers(path, e, key, true);
      out.insert(out.end(), inner.begin(), inner.end());
      continue;
    }
    double v = 0.0;
    try {
      v = e.as<double>();
    } catch (const YAML::Exception&) {
      throw InputError(path, lineOf(e), key, "not a number in the sequence");
    }
    if (!std::isfinite(v)) throw InputError(path, lineOf(e), key, "non-finite number");
    out.push_back(v);
  }
  return out;
}
}  // namespace

std::vector<double> requireNumbers(const std::string& path, const YAML::Node& map,
                                   const std::string& key, std::size_t n) {
  const YAML::Node node = require(path, map, key);
  std::vector<double> v = numbers(path, node, key);
  if (v.size() != n) {
    throw InputError(path, lineOf(node), key,
                     fmt::format("expected {} numbers, found {}", n, v.size()));
  }
  return v;
}

Mat4 requireTransform(const std::string& path, const YAML::Node& map, const std::string& key) {
  const YAML::Node node = require(path, map, key);
  std::vector<double> v;
  if (node.IsMap()) {
    const int rows = requireInt(path, node, "rows");
    const int cols = requireInt(path, node, "cols");
    if (rows != 4 || cols != 4) {
      throw InputError(path, lineOf(node), key,
                       fmt::format("expected a 4x4 matrix, got {}x{}", rows, cols));
    }
    v = requireNumbers(path, node, "data", 16);
  } else {
    v = numbers(path, node, key);
    if (v.size() != 16) {
      throw InputError(path, lineOf(node), key,
                       fmt::format("expected a 4x4 matrix (16 numbers), found {}", v.size()));
    }
  }
  Mat4 T;
  for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = v[static_cast<std::size_t>(i)];
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    throw InputError(path, lineOf(node), key,
                     "the bottom row of the transform is not [0, 0, 0, 1]");
  }
  const Mat3 R = T.topLeftCorner<3, 3>();
  const double err = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (err > 1e-3 || R.determinant() < 0.0) {
    throw InputError(
        path, lineOf(node), key,
        fmt::format("the rotation part is not a rotation (|R^T R - I| = {:.2g}, det {:.3f})", err,
                    R.determinant()));
  }
  return T;
}

}  // namespace mvio::detail
