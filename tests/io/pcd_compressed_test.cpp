// PCD DATA binary_compressed (PCL's LZF-compressed, field-major body): read back exactly, with
// both LZF literal runs and back references, and a corrupt body is an InputError naming the file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../support/temp_dir.h"
#include "fusemap/core/error.h"
#include "fusemap/io/pcd.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

// A small LZF encoder: runs of a byte repeating the one before become back references at
// distance 1 (lengths 3..264), everything else literal runs of at most 32 bytes.
std::vector<unsigned char> LzfCompress(const std::vector<unsigned char>& in) {
  std::vector<unsigned char> out;
  std::vector<unsigned char> literal;
  auto flush = [&] {
    for (size_t a = 0; a < literal.size(); a += 32) {
      const size_t n = std::min<size_t>(32, literal.size() - a);
      out.push_back(static_cast<unsigned char>(n - 1));
      out.insert(out.end(), literal.begin() + static_cast<long>(a),
                 literal.begin() + static_cast<long>(a + n));
    }
    literal.clear();
  };
  size_t i = 0;
  while (i < in.size()) {
    size_t run = 0;
    while (i > 0 && i + run < in.size() && in[i + run] == in[i - 1] && run < 264) ++run;
    if (run >= 3) {
      flush();
      const size_t len = run - 2;  // offset - 1 = 0
      if (len < 7) {
        out.push_back(static_cast<unsigned char>(len << 5));
      } else {
        out.push_back(static_cast<unsigned char>(7 << 5));
        out.push_back(static_cast<unsigned char>(len - 7));
      }
      out.push_back(0);
      i += run;
    } else {
      literal.push_back(in[i++]);
    }
  }
  flush();
  return out;
}

std::string WriteCompressedPcd(const std::string& name, const std::vector<LidarPoint>& pts,
                               bool corrupt = false) {
  const fs::path p =
      test::RemovedAtExit(fs::temp_directory_path() /
                          ("fusemap_pcd_compressed_" + std::to_string(::getpid()) + "_" + name));
  const size_t n = pts.size();
  std::vector<unsigned char> soa(n * 16);  // x..., y..., z..., intensity...
  for (size_t k = 0; k < n; ++k) {
    const float v[4] = {pts[k].x, pts[k].y, pts[k].z, pts[k].intensity};
    for (int f = 0; f < 4; ++f) std::memcpy(&soa[(static_cast<size_t>(f) * n + k) * 4], &v[f], 4);
  }
  std::vector<unsigned char> comp = LzfCompress(soa);
  if (corrupt) comp.resize(comp.size() / 2);
  std::ofstream out(p, std::ios::binary);
  out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
      << "COUNT 1 1 1 1\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n
      << "\nDATA binary_compressed\n";
  const uint32_t sizes[2] = {static_cast<uint32_t>(comp.size()), static_cast<uint32_t>(soa.size())};
  out.write(reinterpret_cast<const char*>(sizes), 8);
  out.write(reinterpret_cast<const char*>(comp.data()), static_cast<std::streamsize>(comp.size()));
  return p.string();
}

TEST(PcdCompressed, ReadsBackEveryPoint) {
  std::vector<LidarPoint> pts(300);
  for (size_t k = 0; k < pts.size(); ++k) {
    pts[k].x = 0.25f * static_cast<float>(k);
    pts[k].y = -3.0f + 0.01f * static_cast<float>(k % 7);
    pts[k].z = 1.5f;          // repeated: back references
    pts[k].intensity = 0.0f;  // repeated: long back references
  }
  const std::string path = WriteCompressedPcd("ok.pcd", pts);
  PcdHeader h;
  const LidarScan s = ReadPcd(path, &h);
  EXPECT_EQ(h.data, "binary_compressed");
  ASSERT_EQ(s.points.size(), pts.size());
  for (size_t k = 0; k < pts.size(); ++k) {
    EXPECT_EQ(s.points[k].x, pts[k].x) << k;
    EXPECT_EQ(s.points[k].y, pts[k].y) << k;
    EXPECT_EQ(s.points[k].z, pts[k].z) << k;
    EXPECT_EQ(s.points[k].intensity, pts[k].intensity) << k;
  }
}

TEST(PcdCompressed, CorruptBodyNamesTheFile) {
  std::vector<LidarPoint> pts(50);
  for (size_t k = 0; k < pts.size(); ++k) pts[k].x = static_cast<float>(k);
  const std::string path = WriteCompressedPcd("corrupt.pcd", pts, /*corrupt=*/true);
  try {
    ReadPcd(path);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find("compressed"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fusemap
