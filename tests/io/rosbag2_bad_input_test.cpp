// Broken ROS 2 bags: each gives one InputError naming the file at fault (metadata.yaml or the
// .db3 storage file) and, for a bad message, its topic and index.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/io/rosbag2_reader.h"
#include "ros1_messages.h"
#include "rosbag2_test_writer.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;
using test::Rosbag2Writer;
using test::ToCdr;

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::path(FUSEMAP_BINARY_DIR) / "tests" / "io" /
                     ("bad_bags2_" + std::to_string(::getpid())) / name;
  fs::create_directories(d.parent_path());
  return d;
}

std_msgs::Header Header(int sec, const char* frame) {
  return test::Header(ros::Time(sec, 250000000), frame);
}

// Four points, x y z (float32), at (1, 2, 3), (4, 5, 6), ...
sensor_msgs::PointCloud2 Cloud(int sec) {
  std::vector<sensor_msgs::PointField> xyz = test::XyziFields();
  xyz.pop_back();  // no intensity
  sensor_msgs::PointCloud2 c = test::Cloud(Header(sec, "lidar"), xyz, 12, 4);
  for (uint32_t k = 0; k < 4; ++k) {
    const float v[3] = {1.0f + 3 * k, 2.0f + 3 * k, 3.0f + 3 * k};
    test::Put(c, k, 0, v);
  }
  return c;
}

// /imu, /odom, /fix, /points: three messages each, one second apart.
fs::path WriteBag(const std::string& name, const std::string& imu_format = "cdr",
                  bool zero_imu_stamp = false) {
  const fs::path folder = TempDir(name);
  Rosbag2Writer bag(folder);
  for (int k = 0; k < 3; ++k) {
    const int64_t t = (100 + k) * 1000000000LL + 260000000;
    const sensor_msgs::Imu imu =
        test::Imu(zero_imu_stamp ? std_msgs::Header() : Header(100 + k, "imu"), 9.8);
    bag.Write("/imu", "sensor_msgs/msg/Imu", t, ToCdr(imu), imu_format);
    bag.Write("/odom", "nav_msgs/msg/Odometry", t,
              ToCdr(test::Odometry(Header(100 + k, "odom"), 1.5)));
    bag.Write("/fix", "sensor_msgs/msg/NavSatFix", t,
              ToCdr(test::Fix(Header(100 + k, "gps"), 48.0, 11.0, 0.0)));
    bag.Write("/points", "sensor_msgs/msg/PointCloud2", t, ToCdr(Cloud(100 + k)));
  }
  return folder;
}

RosbagOptions Topics(const std::string& imu, const std::string& wheel, const std::string& gnss,
                     const std::string& lidar) {
  RosbagOptions o;
  o.topics = {imu, wheel, gnss, lidar};
  return o;
}
RosbagOptions AllTopics() { return Topics("/imu", "/odom", "/fix", "/points"); }

template <typename F>
InputError InputErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError";
  return InputError("", 0, "");
}

bool Contains(const InputError& e, const std::string& text) {
  return std::string(e.what()).find(text) != std::string::npos;
}

// Runs SQL on a storage file (the writer is closed).
void Sql(const fs::path& db3, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db3.c_str(), &db), SQLITE_OK);
  const std::string all = "PRAGMA synchronous = OFF; PRAGMA journal_mode = MEMORY; " + sql;
  EXPECT_EQ(sqlite3_exec(db, all.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sql;
  sqlite3_close(db);
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void Spit(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
}
void Replace(const fs::path& p, const std::string& from, const std::string& to) {
  std::string s = Slurp(p);
  const size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  Spit(p, s.replace(at, from.size(), to));
}

TEST(Rosbag2BadInput, AFolderWithOnlyADb3SaysMetadataYamlIsMissing) {
  const fs::path bag = WriteBag("no_metadata");
  fs::remove(bag / "metadata.yaml");
  for (const fs::path& p : {bag, bag / "bag_0.db3"}) {
    const InputError e = InputErrorOf([&] { ReadRosbag2(p.string(), AllTopics()); });
    EXPECT_EQ(e.file(), (bag / "metadata.yaml").string());
    EXPECT_TRUE(Contains(e, "metadata.yaml is missing")) << e.what();
    EXPECT_TRUE(Contains(e, "only bag_0.db3")) << e.what();
  }
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRosbag2Info(bag.string()); }), "is missing"));
}

TEST(Rosbag2BadInput, MetadataNamingAMissingDb3) {
  const fs::path bag = WriteBag("missing_db3");
  fs::remove(bag / "bag_0.db3");
  const InputError e = InputErrorOf([&] { ReadRosbag2(bag.string(), AllTopics()); });
  EXPECT_EQ(e.file(), (bag / "metadata.yaml").string());
  EXPECT_TRUE(Contains(e, (bag / "bag_0.db3").string() + ", which does not exist")) << e.what();
  EXPECT_GT(e.line(), 0);
}

TEST(Rosbag2BadInput, NotAnSqliteFileAndNotABagDatabase) {
  const fs::path bag = WriteBag("not_sqlite");
  Spit(bag / "bag_0.db3", "this is not a database\n");
  InputError e = InputErrorOf([&] { ReadRosbag2(bag.string(), AllTopics()); });
  EXPECT_EQ(e.file(), (bag / "bag_0.db3").string());
  EXPECT_TRUE(Contains(e, "not an sqlite3 database")) << e.what();
  fs::remove(bag / "bag_0.db3");
  Sql(bag / "bag_0.db3", "CREATE TABLE other(x INTEGER);");
  e = InputErrorOf([&] { ReadRosbag2Info(bag.string()); });
  EXPECT_EQ(e.file(), (bag / "bag_0.db3").string());
  EXPECT_TRUE(Contains(e, "topics table")) << e.what();
}

// Cuts of message 1 of each topic (at every byte of its first 64, then every third byte): an
// error naming the file, the topic and the message index.
TEST(Rosbag2BadInput, ACdrMessageCutShortNamesFileTopicAndIndex) {
  const fs::path bag = WriteBag("cut");
  const fs::path db3 = bag / "bag_0.db3";
  const std::vector<std::pair<std::string, RosbagOptions>> cases = {
      {"/imu", Topics("/imu", "", "", "")},
      {"/odom", Topics("", "/odom", "", "")},
      {"/fix", Topics("", "", "/fix", "")},
      {"/points", Topics("", "", "", "/points")}};
  for (const auto& [topic, options] : cases) {
    // Message 1 of the topic, kept whole in a side table to restore it after each cut.
    const std::string pick =
        "(SELECT m.id FROM messages m JOIN topics t ON m.topic_id = t.id "
        "WHERE t.name = '" +
        topic + "' ORDER BY m.timestamp LIMIT 1 OFFSET 1)";
    Sql(db3,
        "DROP TABLE IF EXISTS keep; CREATE TABLE keep AS SELECT id, data FROM messages WHERE "
        "id = " +
            pick + ";");
    int cuts = 0;
    for (int len = 0; len < 4096; len += len < 64 ? 1 : 3) {  // every byte of the header
      Sql(db3, "UPDATE messages SET data = (SELECT substr(data, 1, " + std::to_string(len) +
                   ") FROM keep) WHERE id = (SELECT id FROM keep);");
      // substr of the whole blob: the message is complete again and the cuts are done.
      try {
        ReadRosbag2(bag.string(), options);
        EXPECT_GT(len, 100) << topic;
        break;
      } catch (const InputError& e) {
        ++cuts;
        EXPECT_EQ(e.file(), db3.string());
        EXPECT_TRUE(Contains(e, "topic " + topic + ", message 1: message cut short")) << e.what();
      }
    }
    EXPECT_GE(cuts, 80) << topic;
    Sql(db3,
        "UPDATE messages SET data = (SELECT data FROM keep) WHERE id = (SELECT id FROM keep);");
  }
}

TEST(Rosbag2BadInput, AScanCutShortAfterTheLogWasReadFailsWhenLoaded) {
  const fs::path bag = WriteBag("cut_later");
  const SensorLog log = ReadRosbag2(bag.string(), AllTopics());
  ASSERT_EQ(log.scans.size(), 3u);
  Sql(bag / "bag_0.db3",
      "UPDATE messages SET data = substr(data, 1, 60) WHERE topic_id = 4 AND timestamp = "
      "101260000000;");
  const InputError e = InputErrorOf([&] { log.LoadScan(1); });
  EXPECT_EQ(e.file(), (bag / "bag_0.db3").string());
  EXPECT_TRUE(Contains(e, "topic /points, scan 1: message cut short")) << e.what();
  EXPECT_EQ(log.LoadScan(2).points.size(), 4u);
}

TEST(Rosbag2BadInput, UnsupportedSerializationFormat) {
  const fs::path bag = WriteBag("json", "json");
  const InputError e = InputErrorOf([&] { ReadRosbag2(bag.string(), AllTopics()); });
  EXPECT_EQ(e.file(), (bag / "bag_0.db3").string());
  EXPECT_TRUE(Contains(e, "topic /imu is serialized as 'json'")) << e.what();
  EXPECT_EQ(ReadRosbag2(bag.string(), Topics("", "/odom", "", "")).wheel.size(), 3u);
}

TEST(Rosbag2BadInput, UnsupportedCdrEncapsulation) {
  const fs::path bag = WriteBag("xcdr2");
  Sql(bag / "bag_0.db3",
      "UPDATE messages SET data = X'00070000' || substr(data, 5) WHERE topic_id = 1;");
  const InputError e = InputErrorOf([&] { ReadRosbag2(bag.string(), AllTopics()); });
  EXPECT_TRUE(Contains(e, "topic /imu, message 0: unsupported CDR encapsulation 0x00 0x07"))
      << e.what();
}

TEST(Rosbag2BadInput, StorageCompressionAndMetadataErrorsNameMetadataYaml) {
  const fs::path bag = WriteBag("meta");
  const fs::path yaml = bag / "metadata.yaml";
  const std::string good = Slurp(yaml);
  auto error = [&] { return InputErrorOf([&] { ReadRosbag2(bag.string(), AllTopics()); }); };

  Replace(yaml, "storage_identifier: sqlite3", "storage_identifier: mcap");
  InputError e = error();
  EXPECT_EQ(e.file(), yaml.string());
  EXPECT_EQ(e.line(), 3);
  EXPECT_TRUE(Contains(e, "storage 'mcap' is not supported")) << e.what();

  Spit(yaml, good);
  Replace(yaml, "compression_format: \"\"", "compression_format: zstd");
  EXPECT_TRUE(Contains(error(), "compressed bags (zstd)")) << error().what();

  Spit(yaml, good);
  Replace(yaml, "  relative_file_paths:", "  other_paths:");
  EXPECT_TRUE(Contains(error(), "has no 'relative_file_paths'")) << error().what();

  Spit(yaml, good);
  Replace(yaml, "nanoseconds_since_epoch: ", "nanoseconds_since_epoch: soon");
  EXPECT_TRUE(Contains(error(), "starting_time.nanoseconds_since_epoch is not a number"))
      << error().what();

  Spit(yaml, "rosbag2_bagfile_information: [unclosed\n");
  e = error();
  EXPECT_EQ(e.file(), yaml.string());
  EXPECT_TRUE(Contains(e, "not valid YAML")) << e.what();

  Spit(yaml, good);
  Replace(yaml, "type: sensor_msgs/msg/Imu", "type: sensor_msgs/msg/Temperature");
  EXPECT_TRUE(Contains(error(),
                       "topic /imu is sensor_msgs/msg/Imu (cdr) here but "
                       "sensor_msgs/msg/Temperature (cdr) in " +
                           yaml.string()))
      << error().what();
}

TEST(Rosbag2BadInput, ConfiguredTopicsMissingOrOfTheWrongType) {
  const fs::path bag = WriteBag("topics");
  InputError e = InputErrorOf([&] { ReadRosbag2(bag.string(), Topics("/imu/data", "", "", "")); });
  EXPECT_EQ(e.file(), bag.string());
  EXPECT_TRUE(Contains(e,
                       "configured topic /imu/data is not in the bag; the bag has: /fix "
                       "(sensor_msgs/msg/NavSatFix) /imu (sensor_msgs/msg/Imu)"))
      << e.what();
  e = InputErrorOf([&] { ReadRosbag2(bag.string(), Topics("", "", "", "/imu")); });
  EXPECT_TRUE(Contains(e,
                       "topic /imu has type sensor_msgs/msg/Imu, which is not supported here "
                       "(expected sensor_msgs/msg/PointCloud2)"))
      << e.what();
  EXPECT_THROW(ReadRosbag2(bag.string(), RosbagOptions{}), ConfigError);
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRosbag2((bag / "absent").string(), AllTopics()); }),
                       "no such ROS 2 bag folder"));
}

TEST(Rosbag2BadInput, ZeroHeaderStampUnlessRecordStampsAreUsed) {
  const fs::path bag = WriteBag("zero_stamp", "cdr", /*zero_imu_stamp=*/true);
  RosbagOptions o = Topics("/imu", "", "", "");
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRosbag2(bag.string(), o); }),
                       "topic /imu, message 0: header stamp is zero"));
  o.stamp = BagStamp::kRecord;
  const SensorLog log = ReadRosbag2(bag.string(), o);
  ASSERT_EQ(log.imu.size(), 3u);
  EXPECT_EQ(log.imu[1].t_ns, 101260000000);
}

// Overwritten bytes anywhere past the sqlite header: sqlite reports a corrupt page, the CDR
// reader a cut or the decoders a bad value, or the damaged values read as other values (the
// format carries no checksum). Either way an InputError naming the .db3 file or a log, never a
// crash or another exception type.
TEST(Rosbag2BadInput, CorruptStorageBytesGiveAnInputErrorOrAValidLog) {
  const fs::path bag = WriteBag("corrupt_src");
  const std::string bytes = Slurp(bag / "bag_0.db3");
  std::mt19937 rng(7);
  int errors = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::string b = bytes;
    const size_t at = 100 + rng() % (b.size() - 100);
    for (size_t i = 0; i < 64 && at + i < b.size(); ++i) b[at + i] = static_cast<char>(rng());
    Spit(bag / "bag_0.db3", b);
    try {
      const SensorLog log = ReadRosbag2(bag.string(), AllTopics());
      for (size_t i = 0; i < log.scans.size(); ++i) log.LoadScan(i);
      ReadRosbag2Info(bag.string());
    } catch (const InputError& e) {
      ++errors;
      EXPECT_EQ(e.file(), (bag / "bag_0.db3").string()) << e.what();
    }
  }
  // Most of this small file is message values and unused page space, which read as other
  // values; 3 of the 40 copies of this seed damage structure sqlite or the decoders detect.
  EXPECT_GE(errors, 3);
}

}  // namespace
}  // namespace fusemap
