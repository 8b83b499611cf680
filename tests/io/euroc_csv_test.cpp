// EuRoC CSV readers: the real files parse, and every kind of bad input names file, line, reason.
#include "fusemap/io/euroc_csv.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "test_support.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

class EurocCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("fusemap_euroc_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& text) {
    const fs::path p = dir_ / "data.csv";
    std::ofstream(p) << text;
    return p.string();
  }
  // Expects ReadEurocImu to throw an InputError at `line` whose reason contains `what`.
  void ExpectImuError(const std::string& text, int line, const std::string& what) {
    const std::string path = Write(text);
    try {
      ReadEurocImu(path);
      FAIL() << "accepted: " << text;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.line(), line) << e.what();
      EXPECT_NE(e.reason().find(what), std::string::npos) << e.what();
    }
  }
  fs::path dir_;
};

constexpr const char* kHeader = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";

TEST_F(EurocCsv, ReadsSamplesAndSkipsComments) {
  const auto s = ReadEurocImu(Write(std::string(kHeader) + "1000000000,0.1,0.2,0.3,1,2,9.81\n"
                                                           "# a comment\n"
                                                           "1005000000, 0.1 ,0.2,0.3,1,2,9.8\n"));
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].t_ns, 1005000000);
  EXPECT_DOUBLE_EQ(s[0].gyro.z(), 0.3);
  EXPECT_DOUBLE_EQ(s[1].acc.z(), 9.8);
}

TEST_F(EurocCsv, RejectsMalformedLines) {
  ExpectImuError(std::string(kHeader) + "1000,0.1,0.2,0.3,1,2\n", 2, "expected 7");
  ExpectImuError(std::string(kHeader) + "1000,0.1,0.2,0.3,1,2,x\n", 2, "not a number");
  ExpectImuError(std::string(kHeader) + "10.5,0.1,0.2,0.3,1,2,3\n", 2, "not an integer");
  ExpectImuError(std::string(kHeader) + "1000,0.1,nan,0.3,1,2,3\n", 2, "not finite");
}

TEST_F(EurocCsv, RejectsRepeatedBackwardAndGappedStamps) {
  ExpectImuError("1000,0,0,0,0,0,9.8\n1000,0,0,0,0,0,9.8\n", 2, "repeated");
  ExpectImuError("2000,0,0,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n1000,0,0,0,0,0,9.8\n", 3, "backwards");
  ExpectImuError("0,0,0,0,0,0,9.8\n5000000,0,0,0,0,0,9.8\n505000000,0,0,0,0,0,9.8\n", 3, "gap");
}

TEST_F(EurocCsv, RejectsMissingAndEmptyFiles) {
  EXPECT_THROW(ReadEurocImu((dir_ / "missing.csv").string()), InputError);
  EXPECT_THROW(ReadEurocImu(Write(kHeader)), InputError);
}

TEST_F(EurocCsv, GroundTruthChecksTheQuaternion) {
  const std::string ok = "1000,1,2,3,1,0,0,0,0.1,0.2,0.3,0,0,0,0,0,0\n";
  EXPECT_EQ(ReadEurocGroundTruth(Write(ok)).size(), 1u);
  const std::string path = Write("1000,1,2,3,2,0,0,0,0.1,0.2,0.3,0,0,0,0,0,0\n");
  try {
    ReadEurocGroundTruth(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 1);
    EXPECT_NE(e.reason().find("quaternion"), std::string::npos);
  }
}

TEST(EurocCsvRealData, ReadsV1_01_easy) {
  FUSEMAP_REQUIRE_DATA("euroc/V1_01_easy/mav0/imu0/data.csv");
  const auto imu = ReadEurocImu((test::DataDir() / "euroc/V1_01_easy/mav0/imu0/data.csv").string());
  const auto gt = ReadEurocGroundTruth(
      (test::DataDir() / "euroc/V1_01_easy/V1_01_easy_groundtruth_20hz_openvins.csv").string());
  EXPECT_GT(imu.size(), 28000u);
  EXPECT_GT(gt.size(), 2800u);
  // 200 Hz.
  const double rate = (imu.size() - 1) / NsToSec(imu.back().t_ns - imu.front().t_ns);
  EXPECT_NEAR(rate, 200.0, 1.0);
}

}  // namespace
}  // namespace fusemap
