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

namespace {

[[noreturn]] void Fail(const std::string& file, const std::string& where, const std::string& why) {
  throw InputError(file, 0, where + ": " + why);
}

// The fields a point is made of (ring falls back to Livox's "line").
struct CloudFields {
  const PointField* x = nullptr;
  const PointField* y = nullptr;
  const PointField* z = nullptr;
  const PointField* intensity = nullptr;
  const PointField* ring = nullptr;
  const PointField* time = nullptr;
};

// Checks the cloud's geometry and fields (little endian, rows within the data, every field within
// a point) and finds the point fields.
CloudFields FindCloudFields(const sensor_msgs::PointCloud2& msg, const std::string& file,
                            const std::string& where) {
  if (msg.is_bigendian) Fail(file, where, "big-endian point clouds are not supported");
  const uint64_t rows = msg.height, cols = msg.width;
  if (static_cast<uint64_t>(msg.row_step) < cols * msg.point_step) {
    Fail(file, where,
         "row_step " + std::to_string(msg.row_step) + " < width " + std::to_string(cols) +
             " * point_step " + std::to_string(msg.point_step));
  }
  if (msg.data.size() < rows * msg.row_step) {
    Fail(file, where,
         "data holds " + std::to_string(msg.data.size()) +
             " bytes, height * row_step = " + std::to_string(rows * msg.row_step));
  }
  CloudFields cf;
  const PointField* fline = nullptr;
  for (const PointField& f : msg.fields) {
    const int size = FieldSize(f.datatype);
    if (size == 0)
      Fail(file, where,
           "field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype));
    if (static_cast<uint64_t>(f.offset) + size > msg.point_step) {
      Fail(file, where,
           "field '" + f.name + "' at offset " + std::to_string(f.offset) +
               " does not fit point_step " + std::to_string(msg.point_step));
    }
    if (f.name == "x") cf.x = &f;
    if (f.name == "y") cf.y = &f;
    if (f.name == "z") cf.z = &f;
    if (f.name == "intensity") cf.intensity = &f;
    if (f.name == "ring") cf.ring = &f;
    if (f.name == "line") fline = &f;
  }
  if (!cf.ring) cf.ring = fline;
  cf.time = PointTimeField(msg);
  if (!cf.x || !cf.y || !cf.z) Fail(file, where, "the cloud has no x, y, z fields");
  return cf;
}

// A point's time field as seconds after the stamp.
double PointTimeAfterStamp(double t, uint8_t datatype, double stamp_s, int64_t stamp_ns) {
  if (IsFloat(datatype)) {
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
  return t;
}

}  // namespace

LidarScan DecodePointCloud2(const sensor_msgs::PointCloud2& msg, int64_t stamp_ns,
                            const std::string& file, const std::string& where) {
  const CloudFields cf = FindCloudFields(msg, file, where);
  const uint64_t rows = msg.height, cols = msg.width;
  LidarScan scan;
  scan.t_ns = stamp_ns;
  scan.has_point_times = cf.time != nullptr;
  scan.points.reserve(rows * cols);
  const double stamp_s = NsToSec(stamp_ns);
  double t_min = std::numeric_limits<double>::infinity(), t_max = -t_min;
  for (uint64_t r = 0; r < rows; ++r) {
    const uint8_t* row = msg.data.data() + r * msg.row_step;
    for (uint64_t c = 0; c < cols; ++c) {
      const uint8_t* p = row + c * msg.point_step;
      LidarPoint pt;
      pt.x = static_cast<float>(ReadAs(cf.x->datatype, p + cf.x->offset));
      pt.y = static_cast<float>(ReadAs(cf.y->datatype, p + cf.y->offset));
      pt.z = static_cast<float>(ReadAs(cf.z->datatype, p + cf.z->offset));
      if (!std::isfinite(pt.x) || !std::isfinite(pt.y) || !std::isfinite(pt.z)) continue;
      if (cf.intensity)
        pt.intensity = static_cast<float>(ReadAs(cf.intensity->datatype, p + cf.intensity->offset));
      if (!std::isfinite(pt.intensity))
        Fail(file, where, "a point intensity is not finite (or beyond float)");
      if (cf.ring) {
        const double ring = ReadAs(cf.ring->datatype, p + cf.ring->offset);
        if (!(ring >= 0.0 && ring <= 65535.0)) Fail(file, where, "a point ring is not in 0..65535");
        pt.ring = static_cast<uint16_t>(ring);
      }
      if (cf.time) {
        const double t = PointTimeAfterStamp(ReadAs(cf.time->datatype, p + cf.time->offset),
                                             cf.time->datatype, stamp_s, stamp_ns);
        // Beyond a day from the stamp is no sweep (and 1e30 s would overflow int64 nanoseconds).
        if (!(std::abs(t) <= 86400.0)) {
          Fail(file, where, "a point time is not finite or more than a day from the stamp");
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
  if (cf.time && !scan.points.empty()) {
    scan.t_start_ns = stamp_ns + SecToNs(t_min);
    scan.t_end_ns = stamp_ns + SecToNs(t_max);
  }
  return scan;
}

}  // namespace fusemap::rosbag_detail
