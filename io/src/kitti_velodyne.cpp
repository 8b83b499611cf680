#include "fusemap/io/kitti_velodyne.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <vector>

#include "fusemap/core/error.h"
#include "kitti_text.h"

// The .bin records are little-endian float32, read here by a plain copy.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "KITTI .bin reading assumes a little-endian host");

namespace fusemap {

LidarScan ReadVelodyneBin(const std::string& path) { return ReadVelodyneBin(path, nullptr); }

LidarScan ReadVelodyneBin(const std::string& path, size_t* dropped_non_finite) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path, 0, "cannot open Velodyne scan");
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path, 0, "cannot determine file size");
  constexpr std::streamoff kRecord = 4 * sizeof(float);
  if (size % kRecord != 0) {
    throw InputError(path, 0,
                     "size " + std::to_string(size) +
                         " bytes is not a multiple of 16 (float32 x y z intensity records)");
  }
  const size_t n = static_cast<size_t>(size / kRecord);
  std::vector<float> raw(4 * n);
  in.seekg(0);
  if (n > 0 && !in.read(reinterpret_cast<char*>(raw.data()), size)) {
    throw InputError(path, 0, "read failed after " + std::to_string(in.gcount()) + " bytes");
  }

  LidarScan scan;
  scan.points.reserve(n);
  size_t dropped = 0;
  for (size_t i = 0; i < n; ++i) {
    const float* r = &raw[4 * i];
    if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2]) ||
        !std::isfinite(r[3])) {
      ++dropped;
      continue;
    }
    LidarPoint p;
    p.x = r[0];
    p.y = r[1];
    p.z = r[2];
    p.intensity = r[3];
    scan.points.push_back(p);
  }
  if (dropped_non_finite) *dropped_non_finite = dropped;
  return scan;
}

LidarScan ReadVelodyneTxt(const std::string& path) {
  const std::vector<std::string> lines = kitti_detail::ReadLines(path);
  LidarScan scan;
  scan.points.reserve(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    if (kitti_detail::IsBlank(lines[i])) continue;
    const int line = static_cast<int>(i) + 1;
    const std::vector<std::string_view> tok = kitti_detail::SplitWs(lines[i]);
    if (tok.size() != 4) {
      throw InputError(path, line,
                       "expected 4 numbers (x y z intensity), found " + std::to_string(tok.size()));
    }
    float v[4];
    bool finite = true;
    for (int k = 0; k < 4; ++k) {
      const std::string_view t = tok[k];
      const bool is_nan_text = t == "nan" || t == "-nan" || t == "NaN" || t == "inf" || t == "-inf";
      if (is_nan_text) {
        finite = false;
        break;
      }
      v[k] = static_cast<float>(kitti_detail::ParseDouble(t, path, line, "point coordinate"));
      if (!std::isfinite(v[k])) {
        throw InputError(path, line, "value '" + std::string(t) + "' is beyond float range");
      }
    }
    if (!finite) continue;
    LidarPoint p;
    p.x = v[0];
    p.y = v[1];
    p.z = v[2];
    p.intensity = v[3];
    scan.points.push_back(p);
  }
  return scan;
}

}  // namespace fusemap
