// TUM / KITTI trajectory files: what is read, what is rejected (with file and line), and that
// writing then reading gives the same poses.
#include "fusemap/io/trajectory_io.h"

#include <gtest/gtest.h>

#include "eval_test_util.h"
#include "fusemap/core/error.h"
#include "test_support.h"

namespace fusemap {
namespace {

using test::ScratchDir;

/// The InputError a call throws (fails the test when it throws nothing or something else).
template <typename F>
InputError CatchInput(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError thrown";
  return InputError("", 0, "");
}

TEST(TrajectoryIo, ReadsTumWithCommentsBlanksCommasAndExactStamps) {
  ScratchDir dir;
  const std::string path =
      dir.Write("a.txt",
                "# timestamp tx ty tz qx qy qz qw\n"
                "\n"
                "1311868164.363181 1 2 3 0 0 0 1\r\n"
                "  1311868164.3997, 4, 5, 6, 0, 0, 0.7071067811865476, 0.7071067811865476\n"
                "1311868165 0 0 0 0 0 0 1.0004\n");
  const Trajectory t = ReadTumTrajectory(path);
  ASSERT_EQ(t.size(), 3u);
  ASSERT_TRUE(t.stamped());
  EXPECT_EQ(t.t_ns[0], 1311868164363181000);
  EXPECT_EQ(t.t_ns[1], 1311868164399700000);
  EXPECT_EQ(t.t_ns[2], 1311868165000000000);
  EXPECT_EQ(t.Position(1), Eigen::Vector3d(4, 5, 6));
  const Eigen::Matrix3d Rz90 =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((t.T_w_b[1].topLeftCorner<3, 3>() - Rz90).norm(), 1e-15);
  // A quaternion rounded off unit norm (within 1e-3) is normalized; norm 2 is refused (below).
  EXPECT_LT((t.T_w_b[2].topLeftCorner<3, 3>() - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_EQ(t.source, path);
}

TEST(TrajectoryIo, RepeatedStampsAreKept) {
  ScratchDir dir;
  const Trajectory t =
      ReadTumTrajectory(dir.Write("r.txt", "1.5 0 0 0 0 0 0 1\n1.5 1 0 0 0 0 0 1\n"));
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.t_ns[0], t.t_ns[1]);
}

TEST(TrajectoryIo, ReadsKittiAsWritten) {
  ScratchDir dir;
  const std::string path =
      dir.Write("k.txt",
                "1 0 0 0 0 1 0 0 0 0 1 0\n"
                "9.999978e-01 5.272628e-04 -2.066935e-03 -4.690294e-02 -5.296506e-04 "
                "9.999992e-01 -1.154865e-03 -2.839928e-02 2.066324e-03 1.155958e-03 "
                "9.999971e-01 8.586941e-01\n");
  const Trajectory t = ReadKittiTrajectory(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_FALSE(t.stamped());
  EXPECT_EQ(t.T_w_b[1](0, 0), 9.999978e-01);  // not re-orthonormalized
  EXPECT_EQ(t.T_w_b[1](2, 3), 8.586941e-01);
  EXPECT_EQ(t.T_w_b[1](3, 3), 1.0);
  EXPECT_EQ(DetectTrajectoryFormat(path), TrajectoryFormat::kKitti);
}

TEST(TrajectoryIo, BadTumLinesNameFileAndLine) {
  ScratchDir dir;
  const std::string good = "1.0 0 0 0 0 0 0 1\n";
  struct Case {
    std::string text;
    int line;
    std::string says;
  };
  const Case cases[] = {
      {good + "2.0 0 0 0 0 0 1\n", 2, "expected 8 values"},
      {good + "2.0 0 0 0 0 0 0 1 5\n", 2, "found 9"},
      {good + "# c\n2.0 0 x 0 0 0 0 1\n", 3, "'x' is not a number"},
      {good + "2.0 0 nan 0 0 0 0 1\n", 2, "not finite"},
      {good + "2.0 0 0 inf 0 0 0 1\n", 2, "not finite"},
      {good + "2.0 0 0 0 0 0 0 0\n", 2, "quaternion is zero"},
      {good + "2.0 0 0 0 1e200 1e200 0 0\n", 2, "quaternion norm"},
      {good + "2.0 0 0 0 0 0 1e308 1\n", 2, "quaternion norm"},
      {good + "2.0 0 0 0 0 0 0 1.01\n", 2, "accepted: 1 +- 0.001"},
      {good + "0.5 0 0 0 0 0 0 1\n", 2, "before the stamp of line 1"},
      {good + "1.0 0 0 0 0 0 0 1\n# c\n0.9 0 0 0 0 0 0 1\n", 4, "must not decrease"},
      {good + "2.0e 0 0 0 0 0 0 1\n", 2, "not a number"},
      {"1 0 0 0 0 1 0 0 0 0 1 0\n", 1, "looks like a KITTI pose line"},
  };
  for (const Case& c : cases) {
    const std::string path = dir.Write("bad.txt", c.text);
    const InputError e = CatchInput([&] { ReadTumTrajectory(path); });
    EXPECT_EQ(e.file(), path) << c.text;
    EXPECT_EQ(e.line(), c.line) << c.text;
    EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << e.what();
  }
}

TEST(TrajectoryIo, BadKittiLinesNameFileAndLine) {
  ScratchDir dir;
  const std::string good = "1 0 0 0 0 1 0 0 0 0 1 0\n";
  const std::string a = dir.Write("a.txt", good + "1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_EQ(CatchInput([&] { ReadKittiTrajectory(a); }).line(), 2);
  const std::string b = dir.Write("b.txt", good + good + "2 0 0 0 0 1 0 0 0 0 1 0\n");
  const InputError eb = CatchInput([&] { ReadKittiTrajectory(b); });
  EXPECT_EQ(eb.line(), 3);
  EXPECT_NE(std::string(eb.what()).find("not a rotation"), std::string::npos);
  const std::string c = dir.Write("c.txt", "1.0 0 0 0 0 0 0 1\n");
  EXPECT_NE(
      std::string(CatchInput([&] { ReadKittiTrajectory(c); }).what()).find("looks like a TUM line"),
      std::string::npos);
  const std::string d = dir.Write("d.txt", good + "1 0 0 0 0 1 0 0 0 0 1 -nan\n");
  EXPECT_EQ(CatchInput([&] { ReadKittiTrajectory(d); }).line(), 2);
  const std::string mirror = dir.Write("m.txt", "-1 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_EQ(CatchInput([&] { ReadKittiTrajectory(mirror); }).line(), 1);
}

TEST(TrajectoryIo, MissingEmptyAndFolderAreErrors) {
  ScratchDir dir;
  const std::string missing = dir.File("nope.txt");
  EXPECT_NE(
      std::string(CatchInput([&] { ReadTumTrajectory(missing); }).what()).find("does not exist"),
      std::string::npos);
  EXPECT_NE(std::string(CatchInput([&] { DetectTrajectoryFormat(missing); }).what())
                .find("does not exist"),
            std::string::npos);
  const std::string empty = dir.Write("empty.txt", "# only a comment\n\n");
  EXPECT_NE(std::string(CatchInput([&] { ReadTumTrajectory(empty); }).what()).find("no poses"),
            std::string::npos);
  EXPECT_NE(std::string(CatchInput([&] { ReadKittiTrajectory(empty); }).what()).find("no poses"),
            std::string::npos);
  EXPECT_NE(std::string(CatchInput([&] { ReadTumTrajectory(dir.File("")); }).what())
                .find("not a regular file"),
            std::string::npos);
  const std::string odd = dir.Write("odd.txt", "1 2 3\n");
  EXPECT_EQ(CatchInput([&] { DetectTrajectoryFormat(odd); }).line(), 1);
  EXPECT_THROW(TrajectoryFormatFromName("euroc", "--format"), ConfigError);
}

TEST(TrajectoryIo, WriteThenReadGivesTheSamePoses) {
  ScratchDir dir;
  Trajectory t = test::WavyTrajectory(50, -1500000001, 33333333);  // negative stamps too
  const std::string tum = dir.File("t.txt");
  const std::string kitti = dir.File("k.txt");
  WriteTumTrajectory(tum, t);
  WriteKittiTrajectory(kitti, t);
  EXPECT_EQ(DetectTrajectoryFormat(tum), TrajectoryFormat::kTum);
  const Trajectory a = ReadTumTrajectory(tum);
  const Trajectory b = ReadKittiTrajectory(kitti);
  ASSERT_EQ(a.size(), t.size());
  ASSERT_EQ(b.size(), t.size());
  EXPECT_EQ(a.t_ns, t.t_ns);
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(b.T_w_b[i], t.T_w_b[i]) << i;                                  // 17 digits: exact
    EXPECT_LT((a.T_w_b[i] - t.T_w_b[i]).cwiseAbs().maxCoeff(), 1e-15) << i;  // via the quaternion
  }
  Trajectory unstamped = b;
  EXPECT_THROW(WriteTumTrajectory(dir.File("u.txt"), unstamped), InputError);
  EXPECT_THROW(WriteKittiTrajectory(dir.File("no/such/dir/k.txt"), t), InputError);
  // StampedPose round trip.
  const std::vector<StampedPose> sp = StampedPosesFromTrajectory(t);
  const Trajectory back = TrajectoryFromStampedPoses(sp, "x");
  for (size_t i = 0; i < t.size(); ++i) EXPECT_LT((back.T_w_b[i] - t.T_w_b[i]).norm(), 1e-14);
}

TEST(TrajectoryIo, ReadsTheSharedTrajectories) {
  FUSEMAP_REQUIRE_DATA("trajectories/fr2_desk_groundtruth.txt");
  const auto dir = test::DataDir() / "trajectories";
  const Trajectory gt =
      ReadTrajectory((dir / "fr2_desk_groundtruth.txt").string(), TrajectoryFormat::kTum);
  const Trajectory orb =
      ReadTrajectory((dir / "fr2_desk_ORB.txt").string(), TrajectoryFormat::kTum);
  EXPECT_EQ(gt.size(), 20957u);  // 20960 lines, 3 of them comments
  EXPECT_EQ(orb.size(), 2893u);
  EXPECT_EQ(gt.t_ns.front(), 1311868163869700000);
  EXPECT_EQ(orb.t_ns.front(), 1311868164363181000);
}

TEST(TrajectoryIo, ReadsKittiOdometryPoses) {
  FUSEMAP_REQUIRE_DATA("kitti/odometry/poses/00.txt");
  const Trajectory t = ReadTrajectory((test::DataDir() / "kitti/odometry/poses/00.txt").string(),
                                      TrajectoryFormat::kKitti);
  EXPECT_EQ(t.size(), 4541u);
  EXPECT_EQ(t.T_w_b[1](0, 3), -4.690294e-02);
}

}  // namespace
}  // namespace fusemap
