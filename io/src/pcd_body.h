// Internal to io: the PCD body in packed array-of-records form, whatever DATA the file declares
// (ascii, binary or binary_compressed), and the layout of one record.
#pragma once

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "fusemap/io/pcd.h"

namespace fusemap::pcd_detail {

/// Where each field of the header sits in a packed record.
struct PcdLayout {
  std::vector<size_t> offsets;  ///< byte offset of each field
  size_t record = 0;            ///< bytes per point
};

PcdLayout LayoutOf(const PcdHeader& h);

/// Reads h.points records from `in` (just after the DATA line, which was line `line_no`) and
/// returns them packed. `remaining` is the count of bytes after the header. Throws InputError
/// naming `path` (and the line, for ascii) on a truncated or corrupt body or an unknown DATA.
std::vector<unsigned char> ReadPcdBody(std::istream& in, const PcdHeader& h,
                                       const PcdLayout& layout, uint64_t remaining,
                                       const std::string& path, int line_no);

/// The densest LZF back-reference: 3 bytes for 264.
constexpr uint64_t kLzfMaxRatio = 88;

}  // namespace fusemap::pcd_detail
