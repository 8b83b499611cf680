// metadata.yaml of a ROS 2 bag (io/src/rosbag2_metadata.cpp): the bytes as the metadata.yaml of
// a folder that also holds the (empty) storage files rosbag2_0.db3 and bag_0.db3.
#include "fuzz_support.h"
#include "rosbag2_metadata.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::filesystem::path dir = fuzz::FreshTempFolder("bag2");
  fuzz::WriteTempFile("bag2/metadata.yaml", fuzz::AsText(data, size));
  fuzz::WriteTempFile("bag2/rosbag2_0.db3", "");
  fuzz::WriteTempFile("bag2/bag_0.db3", "");
  rosbag2_detail::BagMetadata meta;
  if (!fuzz::TypedErrorOrResult([&] { meta = rosbag2_detail::ReadBagMetadata(dir.string()); })) {
    return 0;
  }
  fuzz::Require(meta.storage_identifier == "sqlite3", "accepted a storage other than sqlite3");
  fuzz::Require(!meta.files.empty(), "accepted a bag without storage files");
  for (const std::string& f : meta.files) {
    std::error_code ec;
    fuzz::Require(std::filesystem::is_regular_file(f, ec), "accepted a missing storage file");
  }
  return 0;
}
