#include "rosbag_pointcloud.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"

namespace fusemap::rosbag_detail {
namespace {

using sensor_msgs::PointField;

int FieldSize(uint8_t datatype) {
  switch (datatype) {
    case PointField::INT8:
    case PointField::UINT8:
      return 1;
    case PointField::INT16:
    case PointField::UINT16:
      return 2;
    case PointField::INT32:
    case PointField::UINT32:
    case PointField::FLOAT32:
      return 4;
    case PointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

bool IsFloat(uint8_t datatype) {
  return datatype == PointField::FLOAT32 || datatype == PointField::FLOAT64;
}

template <typename T>
double Read(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}

double ReadAs(uint8_t datatype, const uint8_t* p) {
  switch (datatype) {
    case PointField::INT8:
      return Read<int8_t>(p);
    case PointField::UINT8:
      return Read<uint8_t>(p);
    case PointField::INT16:
      return Read<int16_t>(p);
    case PointField::UINT16:
      return Read<uint16_t>(p);
    case PointField::INT32:
      return Read<int32_t>(p);
    case PointField::UINT32:
      return Read<uint32_t>(p);
    case PointField::FLOAT32:
      return Read<float>(p);
    default:
      return Read<double>(p);
  }
}

}  // namespace

const sensor_msgs::PointField* PointTimeField(const sensor_msgs::PointCloud2& msg) {
  for (const char* name : {"time", "t", "offset_time", "timestamp"}) {
    for (const PointField& f : msg.fields) {
      if (f.name == name && FieldSize(f.datatype) > 0) return &f;
    }
  }
  return nullptr;
}

std::string DescribePointTime(const sensor_msgs::PointCloud2& msg) {
  const PointField* f = PointTimeField(msg);
  if (!f) return "";
  const char* unit =
      IsFloat(f->datatype) ? "seconds after the stamp, or absolute" : "nanoseconds after the stamp";
  return "field '" + f->name + "' (" + unit + ")";
}

LidarScan DecodePointCloud2(const sensor_msgs::PointCloud2& msg, int64_t stamp_ns,
                            const std::string& file, const std::string& where) {
  auto fail = [&](const std::string& why) { throw InputError(file, 0, where + ": " + why); };
  if (msg.is_bigendian) fail("big-endian point clouds are not supported");
  const uint64_t rows = msg.height, cols = msg.width;
  if (static_cast<uint64_t>(msg.row_step) < cols * msg.point_step) {
    fail("row_step " + std::to_string(msg.row_step) + " < width " + std::to_string(cols) +
         " * point_step " + std::to_string(msg.point_step));
  }
  if (msg.data.size() < rows * msg.row_step) {
    fail("data holds " + std::to_string(msg.data.size()) +
         " bytes, height * row_step = " + std::to_string(rows * msg.row_step));
  }
  const PointField* fx = nullptr;
  const PointField* fy = nullptr;
  const PointField* fz = nullptr;
  const PointField* fi = nullptr;
  const PointField* fr = nullptr;
  const PointField* fline = nullptr;
  for (const PointField& f : msg.fields) {
    const int size = FieldSize(f.datatype);
    if (size == 0)
      fail("field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype));
    if (static_cast<uint64_t>(f.offset) + size > msg.point_step) {
      fail("field '" + f.name + "' at offset " + std::to_string(f.offset) +
           " does not fit point_step " + std::to_string(msg.point_step));
    }
    if (f.name == "x") fx = &f;
    if (f.name == "y") fy = &f;
    if (f.name == "z") fz = &f;
    if (f.name == "intensity") fi = &f;
    if (f.name == "ring") fr = &f;
    if (f.name == "line") fline = &f;
  }
  if (!fr) fr = fline;
  const PointField* ft = PointTimeField(msg);
  if (!fx || !fy || !fz) fail("the cloud has no x, y, z fields");

  LidarScan scan;
  scan.t_ns = stamp_ns;
  scan.has_point_times = ft != nullptr;
  scan.points.reserve(rows * cols);
  const double stamp_s = NsToSec(stamp_ns);
  double t_min = std::numeric_limits<double>::infinity(), t_max = -t_min;
  for (uint64_t r = 0; r < rows; ++r) {
    const uint8_t* row = msg.data.data() + r * msg.row_step;
    for (uint64_t c = 0; c < cols; ++c) {
      const uint8_t* p = row + c * msg.point_step;
      LidarPoint pt;
      pt.x = static_cast<float>(ReadAs(fx->datatype, p + fx->offset));
      pt.y = static_cast<float>(ReadAs(fy->datatype, p + fy->offset));
      pt.z = static_cast<float>(ReadAs(fz->datatype, p + fz->offset));
      if (!std::isfinite(pt.x) || !std::isfinite(pt.y) || !std::isfinite(pt.z)) continue;
      if (fi) pt.intensity = static_cast<float>(ReadAs(fi->datatype, p + fi->offset));
      if (!std::isfinite(pt.intensity)) fail("a point intensity is not finite (or beyond float)");
      if (fr) {
        const double ring = ReadAs(fr->datatype, p + fr->offset);
        if (!(ring >= 0.0 && ring <= 65535.0)) fail("a point ring is not in 0..65535");
        pt.ring = static_cast<uint16_t>(ring);
      }
      if (ft) {
        double t = ReadAs(ft->datatype, p + ft->offset);
        if (IsFloat(ft->datatype)) {
          // Absolute when nearer the stamp than zero (seconds, else nanoseconds): firing times
          // lie within a sweep of the stamp, stamps are far from zero.
          if (std::abs(t - stamp_s) < std::abs(t)) {
            t -= stamp_s;  // absolute seconds
          } else if (std::abs(t - static_cast<double>(stamp_ns)) < std::abs(t)) {
            t = 1e-9 * (t - static_cast<double>(stamp_ns));  // absolute nanoseconds
          }
        } else {
          t *= 1e-9;  // integer nanoseconds after the stamp
        }
        // Beyond a day from the stamp is no sweep (and 1e30 s would overflow int64 nanoseconds).
        if (!(std::abs(t) <= 86400.0)) {
          fail("a point time is not finite or more than a day from the stamp");
        }
        pt.dt_s = static_cast<float>(t);
        t_min = std::min(t_min, t);
        t_max = std::max(t_max, t);
      }
      scan.points.push_back(pt);
    }
  }
  scan.t_start_ns = stamp_ns;
  scan.t_end_ns = stamp_ns;
  if (ft && !scan.points.empty()) {
    scan.t_start_ns = stamp_ns + SecToNs(t_min);
    scan.t_end_ns = stamp_ns + SecToNs(t_max);
  }
  return scan;
}

}  // namespace fusemap::rosbag_detail
