// Internal to io: the packed float32 x y z intensity records that the binary PCD and PLY writers
// share, and the size check their readers share.
#pragma once

#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/core/types.h"

namespace fusemap::detail {

/// Writes one little-endian float32 record (x, y, z, intensity) per point; throws InputError
/// naming `path` when the stream fails.
inline void WriteXyziFloat32(std::ostream& out, const std::vector<LidarPoint>& points,
                             const std::string& path) {
  std::vector<float> buf(4 * points.size());
  for (size_t k = 0; k < points.size(); ++k) {
    buf[4 * k + 0] = points[k].x;
    buf[4 * k + 1] = points[k].y;
    buf[4 * k + 2] = points[k].z;
    buf[4 * k + 3] = points[k].intensity;
  }
  out.write(reinterpret_cast<const char*>(buf.data()),
            static_cast<std::streamsize>(buf.size() * sizeof(float)));
  if (!out) throw InputError(path, 0, "write failed");
}

/// Bytes from the stream's position to the end of the file (0 when it cannot tell); a reader
/// compares a header's point count with it before allocating anything.
inline uint64_t RemainingBytes(std::istream& in) {
  const std::streamoff here = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff end = in.tellg();
  in.seekg(here);
  return here < 0 || end < here ? 0 : static_cast<uint64_t>(end - here);
}

}  // namespace fusemap::detail
