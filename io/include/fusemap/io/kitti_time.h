// KITTI raw time stamps: one per line, `YYYY-MM-DD hh:mm:ss.fffffffff` (the fraction has 0-9
// digits). They are taken as UTC and converted to integer nanoseconds since the Unix epoch
// exactly (no pass through double). KITTI wrote the recording PC's clock; only differences matter.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fusemap {

/// Parses one stamp. Throws InputError(file, line, ...) quoting the text when it is malformed or a
/// field is out of range (year 1678-2261, the span of int64 nanoseconds; month 1-12, day valid for
/// the month, hour < 24, minute < 60, second < 61).
int64_t ParseKittiTimestamp(std::string_view text, const std::string& file = "", int line = 0);

/// Formats nanoseconds since the epoch as a KITTI stamp with 9 fraction digits (the inverse).
std::string FormatKittiTimestamp(int64_t t_ns);

/// Reads a timestamps*.txt file: one stamp per line, trailing blank lines allowed. Throws
/// InputError naming the file and line on a malformed stamp, a blank line inside the file, or a
/// stamp earlier than the one before it (equal stamps are allowed).
std::vector<int64_t> ReadKittiTimestamps(const std::string& path);

/// Decimal seconds (e.g. `1317042145.594360375`, `-0.5`, `1.037359e-01`) to nanoseconds. Plain
/// decimals are converted digit by digit (exact to 1 ns); exponent forms go through double.
/// Throws InputError(file, line, ...) when the text is not a number.
int64_t ParseSecondsToNs(std::string_view text, const std::string& file = "", int line = 0);

}  // namespace fusemap
