// A folder of lidar scans: PCD, PLY or KITTI .bin files, one scan each, directly in the folder or
// in Scans/, scans/ or velodyne/ below it, in file-name order, stamped by times.txt or by their
// numeric file names. The scans are taken as they are (in the lidar frame, already
// motion-compensated, as key-frame exports of other mapping systems are), without IMU, GNSS or
// ground truth; the body frame is the lidar frame.
//
// Stamps: `times.txt` beside the scans (in the folder itself, else in the scan subfolder), one
// time in seconds per line (e.g. UNIX time, or seconds from the start), one line per scan in
// scan order. Without it, each file name's stem is the stamp: a plain integer above 1e12 is
// nanoseconds (UNIX nanoseconds have 19 digits; 1e12 s would be 31,000 years), any other number
// seconds (`1577836980.0991046.pcd`, `12.5.ply`, `000042.bin` = 42 s). Stamps must increase
// strictly.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fusemap/io/sensor_log.h"

namespace fusemap {

enum class ScanFileFormat { kPcd, kPly, kKittiBin };

/// "pcd", "ply", "bin".
const char* ScanFileFormatName(ScanFileFormat format);

/// The scan files of a folder, sorted.
struct ScanFolderListing {
  std::string scan_dir;  ///< where the files are (the folder or its subfolder)
  ScanFileFormat format = ScanFileFormat::kPcd;
  std::vector<std::string> files;  ///< full paths, in scan order
};

/// The folder's scan subfolder and files. Order: by file name (byte order), except that when
/// every stem is a number they are sorted by value (so `2.pcd` comes before `10.pcd`). Throws
/// InputError naming the folder when it holds no scan file, or more than one format.
ScanFolderListing ListScanFolder(const std::string& folder);

/// The files of `dir` with extension `ext` (".bin"), in the order above; empty when none.
std::vector<std::string> ListFilesWithExtension(const std::string& dir, const std::string& ext);

/// Strictly increasing stamps of a times.txt (seconds, one per line, blank lines skipped) as
/// nanoseconds. Throws InputError naming the file and line on a line that is not one number or a
/// stamp not after the one before, and naming the file when it holds not exactly `expected`
/// stamps (what `for_what` names, e.g. "scans in DIR").
std::vector<int64_t> ReadScanTimes(const std::string& path, size_t expected,
                                   const std::string& for_what);

/// Loads the scans of one format: stamps from the ScanInfo, no per-point times kept when
/// `keep_point_times` is false.
std::shared_ptr<const ScanLoader> MakeScanLoader(ScanFileFormat format, bool keep_point_times);

/// Reads a scan folder (see above). Throws InputError naming the file (and line) on a folder
/// without scans, mixed formats, a times.txt whose count differs from the scans', a malformed or
/// non-increasing stamp, or a file name that is not a stamp when there is no times.txt.
SensorLog ReadScanFolder(const std::string& folder);

}  // namespace fusemap
